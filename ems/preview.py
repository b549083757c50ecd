"""What a controller with preview expects ahead: the reference run's demand, aligned with the real run.

A predictive controller knows the duty as planned (``ems.demand``: the bus demand of a reference run,
interval by interval). The real run drifts from it: a heavier train accelerates more slowly, a dwell
lasts longer, the train stops where the plan has no stop. ``PreviewClock`` maps the real run's progress
to the reference run's clock, so that the preview shows what comes next where the train is, not what
came next at the same wall time:

* moving: the reference time at which the reference train was at the same distance along the path in
  the same movement (the movement is found from the distance and the duty's stops, not from the real
  run's movement counter, which an unplanned stop advances);
* standing at one of the duty's stops (or at the start): the reference arrival there plus the time
  stood, held one control step before the reference departure while the real train waits longer;
* standing anywhere else (an unplanned stop): the reference time at that place, held.

For a speed trace, which has no stops to align to, the clock is the real clock.

``horizon_means`` gives the mean traction and aux demand of the reference run over the intervals of a
horizon starting at a reference time, as exact energy means (cumulative energy interpolated at the
interval ends). After the reference run's end the demand is the train standing: no traction, the last
aux demand.
"""
from __future__ import annotations

import numpy as np

STOP_TOL_M = 0.5  # a train within this of a stop stands at that stop
TAIL_S = 1e7      # the standing tail after the reference run's end, long enough for any horizon


class PreviewClock:
    """Real run progress -> reference time [s]; stateful (remembers when the present standing began)."""

    def __init__(self, demand, hold_s: float = 1.0):
        """``hold_s``: a wait beyond the reference dwell holds the clock this long before the departure."""
        self.hold_s = hold_s
        self.stops = np.asarray(demand.stops_m if demand.stops_m is not None else [], dtype=float)
        self.dep = np.asarray(demand.departures_s if demand.departures_s is not None else [], dtype=float)
        self.arr = np.asarray(demand.arrivals_s if demand.arrivals_s is not None else [], dtype=float)
        self.by_time = len(self.stops) == 0 or demand.s_m is None
        if not self.by_time:
            t = np.arange(len(demand.s_m)) * demand.dt_s
            self._moves = []
            starts = np.concatenate([[0.0], self.stops[:-1]])
            for j in range(len(self.stops)):
                inside = (t > self.dep[j]) & (t < self.arr[j])
                ts = np.concatenate([[self.dep[j]], t[inside], [self.arr[j]]])
                ss = np.concatenate([[starts[j]], demand.s_m[inside], [self.stops[j]]])
                ss = np.maximum.accumulate(ss)
                ss, first = np.unique(ss, return_index=True)
                self._moves.append((ss, ts[first]))
        self._key = None
        self._since = 0.0

    def _time_at(self, j: int, s: float) -> float:
        ss, ts = self._moves[min(j, len(self._moves) - 1)]
        return float(np.interp(s, ss, ts))

    def reference_time(self, t: float, s_m: float, standing: bool) -> float:
        """The reference run's time that corresponds to the real run at time ``t``, distance ``s_m``."""
        if self.by_time:
            return t
        n = len(self.stops)
        if not standing:
            self._key = None
            j = int(np.searchsorted(self.stops, s_m, side="right"))
            return self._time_at(j, s_m) if j < n else float(self.arr[-1])
        j = int(np.searchsorted(self.stops, s_m - STOP_TOL_M))
        if j < n and abs(self.stops[j] - s_m) <= STOP_TOL_M:
            key, arrived, nxt = ("stop", j), self.arr[j], j + 1
        elif s_m <= STOP_TOL_M:
            key, arrived, nxt = ("start", -1), 0.0, 0
        else:
            self._key = None  # an unplanned stop: the place decides
            return self._time_at(j, s_m)
        if key != self._key:
            self._key, self._since = key, t
        tau = arrived + (t - self._since)
        if nxt < n:
            tau = min(tau, max(self.dep[nxt] - self.hold_s, arrived))
        return float(tau)


class DemandPreview:
    """Exact interval means of the reference demand over any horizon grid."""

    def __init__(self, demand):
        dt = demand.dt_s
        n = demand.n
        self.end_s = n * dt
        t = np.arange(n + 2) * dt
        t[-1] = self.end_s + TAIL_S
        aux_tail = float(demand.p_aux_base_W[-1]) if n else 0.0
        p_trac = np.concatenate([demand.p_trac_W, [0.0]])
        p_aux = np.concatenate([demand.p_aux_base_W, [aux_tail]])
        self._t = t
        self._dt = dt
        self._need = np.concatenate([demand.p_trac_W + demand.p_aux_base_W, [aux_tail]])
        self._e_trac = np.concatenate([[0.0], np.cumsum(p_trac * np.diff(t))])
        self._e_aux = np.concatenate([[0.0], np.cumsum(p_aux * np.diff(t))])

    def horizon_means(self, tau_s: float, edges_s: np.ndarray):
        """Mean traction and aux demand [W] over ``[tau + edges[k], tau + edges[k + 1]]``."""
        x = tau_s + edges_s
        width = np.diff(edges_s)
        return (np.diff(np.interp(x, self._t, self._e_trac)) / width,
                np.diff(np.interp(x, self._t, self._e_aux)) / width)

    def horizon_extremes(self, tau_s: float, edges_s: np.ndarray):
        """Least and largest demand [W] (traction plus aux, at the reference's interval resolution) within
        each interval of the horizon: the peaks that the interval means smooth away."""
        n = len(self._need)
        first = np.minimum((tau_s + edges_s[:-1]) / self._dt + 1e-9, n - 1).astype(np.int64)
        last = np.minimum(np.ceil((tau_s + edges_s[1:]) / self._dt - 1e-9).astype(np.int64), n)
        last = np.maximum(last, first + 1)
        need = self._need[:last[-1]]
        return np.minimum.reduceat(need, first), np.maximum.reduceat(need, first)

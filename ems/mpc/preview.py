"""What a controller with preview expects ahead: the reference run's demand, aligned with the real run.

A predictive controller knows the duty as planned (``ems.optimal.demand``: the bus demand of a reference run,
interval by interval). The real run drifts from it: a heavier train accelerates more slowly, a dwell
lasts longer, the train stops where the plan has no stop. ``PreviewClock`` maps the real run's progress
to the reference run's clock, so that the preview shows what comes next where the train is, not what
came next at the same wall time:

* moving: the reference time at which the reference train was at the same distance along the path in
  the same movement (the movement is found from the distance and the duty's stops, not from the real
  run's movement counter, which an unplanned stop advances);
* standing at one of the duty's stops (or at the start): the reference arrival there plus the time
  stood, held one control step (``hold_s``) before the reference departure while the real train waits
  longer;
* standing anywhere else (an unplanned stop): the reference time at that place, held.

For a speed trace, which has no stops to align to, the clock is the real clock.

An overdue wait: the departure is unknown
-----------------------------------------
A held clock alone would show the departure ``hold_s`` ahead for as long as the train waits. A controller
that plans on that preview keeps preparing for a departure that does not come: it keeps its engine
running through the overdue wait before a heavy draw (the next block, seen through the held clock,
always holds the draw), fills the battery and sends the rest to the braking resistor. So the clock also
says how
much longer the train is expected to stand (``PreviewPosition.wait_s``): a wait that has overrun the
reference (``overdue_s``: the time stood since the clock was held; at an unplanned stop, since the
train stopped) is expected to overrun by as much again (``expected_wait_s``: the median of a duration of
unknown scale that has lasted that long, the "Copernican" estimate). With no delay yet the plan's
departure is ``hold_s`` ahead, as before; the longer the delay, the further ahead the departure is
expected. The preview inserts that wait, standing at the reference's aux demand at the held time, before
the reference continues (``DemandPreview``, argument ``wait_s``). (Not an unbounded wait: a departure
that is a little late is still prepared for as planned. Readiness for a departure that may come at any
moment is the controller's own check on the preview without the wait, see ``ems.mpc.controller``.)

``horizon_means`` gives the mean traction and aux demand of the reference run over the intervals of a
horizon starting at a reference time, as exact energy means (cumulative energy interpolated at the
interval ends). After the reference run's end the demand is the train standing: no traction, the last
aux demand. With an expected wait ``wait_s`` the horizon's first ``wait_s`` seconds are the train
standing (no traction, the aux demand of the reference at ``tau``), then the reference from ``tau``.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

STOP_TOL_M = 0.5  # a train within this of a stop stands at that stop
TAIL_S = 1e7      # the standing tail after the reference run's end, long enough for any horizon


def expected_wait_s(overdue_s: float) -> float:
    """How much longer [s] a train is expected to stand, beyond the reference's remaining dwell, once it has
    stood ``overdue_s`` [s] longer than the reference: as much again (the median remaining length of a
    duration of unknown scale that has lasted ``overdue_s``). Zero when it is not overdue."""
    return max(float(overdue_s), 0.0)


class PreviewPosition(NamedTuple):
    """Where a real run stands in the reference run: the reference time ``tau_s`` [s] from which the
    preview runs, after ``wait_s`` [s] of standing still expected first (an overdue wait)."""
    tau_s: float
    wait_s: float = 0.0

    def reference_time_at(self, ahead_s: float) -> float:
        """The reference time [s] that the preview shows ``ahead_s`` [s] from now."""
        return self.tau_s + max(ahead_s - self.wait_s, 0.0)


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
        """The reference run's time [s] that corresponds to the real run at time ``t`` [s], distance
        ``s_m`` [m]."""
        return self.position(t, s_m, standing).tau_s

    def position(self, t: float, s_m: float, standing: bool) -> PreviewPosition:
        """The reference time [s] for the real run at time ``t`` [s], distance ``s_m`` [m], and the standing
        still [s] expected before the preview goes on from there (nonzero only in an overdue wait)."""
        if self.by_time:
            return PreviewPosition(t)
        n = len(self.stops)
        if not standing:
            self._key = None
            j = int(np.searchsorted(self.stops, s_m, side="right"))
            return PreviewPosition(self._time_at(j, s_m) if j < n else float(self.arr[-1]))
        j = int(np.searchsorted(self.stops, s_m - STOP_TOL_M))
        if j < n and abs(self.stops[j] - s_m) <= STOP_TOL_M:
            key, arrived, nxt = ("stop", j), self.arr[j], j + 1
        elif s_m <= STOP_TOL_M:
            key, arrived, nxt = ("start", -1), 0.0, 0
        else:  # an unplanned stop: the place decides, and its length is unknown from the start
            key = ("unplanned", j)
            if key != self._key:
                self._key, self._since = key, t
            return PreviewPosition(self._time_at(j, s_m), expected_wait_s(t - self._since))
        if key != self._key:
            self._key, self._since = key, t
        tau = arrived + (t - self._since)
        held = max(self.dep[nxt] - self.hold_s, arrived) if nxt < n else math.inf
        return PreviewPosition(float(min(tau, held)), expected_wait_s(tau - held))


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
        self._aux = p_aux
        self._peak = np.concatenate([demand.p_trac_max_W, [0.0]])
        self._v = np.concatenate([demand.v_mps, [0.0]])
        self._v_mid_s = (np.arange(len(self._v)) + 0.5) * dt
        self._e_trac = np.concatenate([[0.0], np.cumsum(p_trac * np.diff(t))])
        self._e_aux = np.concatenate([[0.0], np.cumsum(p_aux * np.diff(t))])

    def standing_aux_W(self, tau_s: float) -> float:
        """The reference's aux demand [W] in its interval at ``tau_s`` [s]: what a train waiting there needs."""
        k = min(max(int(tau_s / self._dt + 1e-9), 0), len(self._aux) - 1)
        return float(self._aux[k])

    def peak_traction_W(self, tau_s: float, width_s: float) -> float:
        """The reference run's largest motoring DC power [W] within ``[tau_s, tau_s + width_s]`` [s] (over the
        reference's intervals that the window touches; zero after its end)."""
        first = min(max(int(tau_s / self._dt + 1e-9), 0), len(self._peak) - 1)
        last = min(max(math.ceil((tau_s + width_s) / self._dt - 1e-9), first + 1), len(self._peak))
        return float(self._peak[first:last].max())

    def speed_mps(self, tau_s: float) -> float:
        """The reference run's speed [m/s] at ``tau_s`` [s] (its interval means, interpolated between the
        intervals' midpoints; standing after its end)."""
        return float(np.interp(tau_s, self._v_mid_s, self._v))

    def horizon_means(self, tau_s: float, edges_s: np.ndarray, wait_s: float = 0.0):
        """Mean traction and aux demand [W] over the horizon's intervals ``[edges[k], edges[k + 1]]`` [s]
        from now: standing for the first ``wait_s`` [s], then the reference from ``tau_s`` [s]."""
        x = tau_s + np.maximum(edges_s - wait_s, 0.0)
        stood = np.minimum(edges_s, wait_s)
        width = np.diff(edges_s)
        e_aux = np.interp(x, self._t, self._e_aux) + self.standing_aux_W(tau_s) * stood
        return np.diff(np.interp(x, self._t, self._e_trac)) / width, np.diff(e_aux) / width

    def horizon_extremes(self, tau_s: float, edges_s: np.ndarray, wait_s: float = 0.0):
        """Least and largest demand [W] (traction plus aux, at the reference's interval resolution) within
        each interval of the horizon (standing for the first ``wait_s`` [s], as ``horizon_means``): the peaks
        that the interval means smooth away."""
        n = len(self._need)
        x = tau_s + np.maximum(edges_s - wait_s, 0.0)
        first = np.minimum(x[:-1] / self._dt + 1e-9, n - 1).astype(np.int64)
        last = np.minimum(np.ceil(x[1:] / self._dt - 1e-9).astype(np.int64), n)
        last = np.maximum(last, first + 1)
        need = self._need[:last[-1]]
        lo, hi = np.minimum.reduceat(need, first), np.maximum.reduceat(need, first)
        if wait_s > 0.0:
            aux = self.standing_aux_W(tau_s)
            standing = edges_s[1:] <= wait_s + 1e-9    # the whole interval within the wait
            partly = edges_s[:-1] < wait_s - 1e-9      # the wait ends within it
            lo = np.where(standing, aux, np.where(partly, np.minimum(lo, aux), lo))
            hi = np.where(standing, aux, np.where(partly, np.maximum(hi, aux), hi))
        return lo, hi

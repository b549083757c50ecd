"""How well a run did its duty: the time it lost against the train control's own schedule, and how closely
it followed a measured speed trace.

Time lost, one definition for both kinds of duty: the delay at the end of the duty, never negative and
never more than the run's duration.

* A distance-based duty: the lateness of a stop is its actual arrival minus its arrival in the train
  control's own schedule without force or power limits (``sim.driver.ideal_arrivals``). Lateness carries
  on from stop to stop (a late train leaves late after its dwell), so the duty's delay is the last stop's
  lateness, and the delay a stop ADDED is its lateness minus the one before it. (Adding up the latenesses
  counts the same delay again at every later stop.)
* A speed trace: the train control asks for the trace's speed, never more than the locomotive's maximum
  (``sim.driver.train_control``). The lag of the train at time ``t``, where it is more than ``BEHIND_M``
  behind the trace's position, is ``t`` minus the time at which the trace had covered the distance the train
  has covered (0 elsewhere); the duty's delay is the lag at the trace's end: the
  time the train needed beyond the trace's to cover its own distance. A train that ends short of the
  trace's distance by more than ``trace_tolerance_m`` (or that was asked for more than its maximum speed)
  did not follow the trace: the run is not completed, and its status says where and by how much.
"""
from __future__ import annotations

import math

import numpy as np

from sim.units import KMH_PER_MPS

TRACE_SHORT_M = 10.0       # a train this far short of a trace's distance has not followed it (a wagon's
                           # length: a measured trace's odometer error over a shift is below it)
TRACE_SHORT_SHARE = 0.005  # ... or 0.5 % of the trace's distance, whichever is larger (odometer slip)
LAG_S = 5.0                # the train counts as behind the trace while its lag exceeds this (a signal's
                           # reaction time; the odometer and clock resolution of a logged trace are ~1 s)
BEHIND_M = 1.0             # a train less than this behind the trace's position is on it (the step's
                           # integration of a 1-s trace drifts by centimetres; a wagon is 15 m)
VMAX_MARGIN_MPS = 0.5 / KMH_PER_MPS   # a trace above the maximum speed by less than this (0.5 km/h, a
                                      # speedometer's resolution) is not reported as too fast


def stop_delays(ideal_s, actual_s):
    """Per stop ``(lateness [s], delay this stop added [s])``. ``ideal_s``: the train control's own
    arrival times; ``actual_s``: the run's (< 0: not reached, lateness inf). A stop's added delay is its
    lateness minus the previous stop's, at least 0."""
    out, before = [], 0.0
    for ideal, real in zip(ideal_s, actual_s):
        late = float(real - ideal) if real >= 0 else math.inf
        added = max(late - before, 0.0) if math.isfinite(late) else math.inf
        out.append((late, added))
        if math.isfinite(late):
            before = max(late, 0.0)
    return out


def duty_delay_s(delays, duration_s: float) -> float:
    """The delay at the end of a distance-based duty: the last stop's lateness, within [0, duration]."""
    if not delays:
        return 0.0
    late = delays[-1][0]
    return math.inf if not math.isfinite(late) else min(max(late, 0.0), max(duration_s, 0.0))


def trace_distance_m(trace_t_s, trace_v_mps, t_s):
    """The distance [m] the trace has covered at the times ``t_s``: the exact integral of its speed,
    linear between samples (as the train control reads it)."""
    t, v = np.asarray(trace_t_s, float), np.asarray(trace_v_mps, float)
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
    tq = np.clip(np.asarray(t_s, float), t[0], t[-1])
    k = np.clip(np.searchsorted(t, tq, side="right") - 1, 0, len(t) - 2)
    h = tq - t[k]
    slope = (v[k + 1] - v[k]) / (t[k + 1] - t[k])
    return cum[k] + v[k] * h + 0.5 * slope * h * h


def _time_trace_reached(trace_t_s, trace_v_mps, s_m):
    """The earliest time [s] at which the trace had covered ``s_m`` (its end time if it never did)."""
    t = np.asarray(trace_t_s, float)
    fine = np.linspace(t[0], t[-1], max(int((t[-1] - t[0]) / 0.1) + 1, 2))   # 0.1 s: the plant's step
    cum = trace_distance_m(trace_t_s, trace_v_mps, fine)
    k = np.searchsorted(cum, np.asarray(s_m, float) - 1e-9, side="left")
    return fine[np.minimum(k, len(fine) - 1)]


def trace_following(trace_t_s, trace_v_mps, t_s, s_m, v_mps, end_s: float, vmax_mps: float) -> dict:
    """What the train did against the trace, from its logged time ``t_s``, position ``s_m`` and speed
    ``v_mps`` up to the trace's end ``end_s``: distance short at the end, the largest and the mean speed
    error, the time spent more than ``LAG_S`` behind and the largest lag with where, the lag at the end
    (the time lost), and the largest excess of the trace over ``vmax_mps``. ``followed`` is False where the
    train ended short by more than the tolerance or the trace was too fast."""
    t, s, v = (np.asarray(x, float) for x in (t_s, s_m, v_mps))
    keep = t <= end_s + 1e-9
    t, s, v = t[keep], s[keep], v[keep]
    tt, tv = np.asarray(trace_t_s, float), np.asarray(trace_v_mps, float)
    target = trace_distance_m(tt, tv, end_s)
    reached = _time_trace_reached(tt, tv, s) if len(s) else np.zeros(0)
    behind = s < trace_distance_m(tt, tv, t) - BEHIND_M
    lag = np.where(behind, np.maximum(t - reached, 0.0), 0.0)
    err = np.abs(v - np.interp(t, tt, tv)) if len(t) else np.zeros(1)
    dt = np.diff(t, prepend=t[0]) if len(t) else np.zeros(0)
    worst = int(np.argmax(lag)) if len(lag) else 0
    over = tv - vmax_mps
    k_over = int(np.argmax(over))
    short_m = float(target - (s[-1] if len(s) else 0.0))
    tolerance_m = max(TRACE_SHORT_M, TRACE_SHORT_SHARE * float(target))
    too_fast = bool(over[k_over] > VMAX_MARGIN_MPS)
    out = {
        "trace_distance_m": float(target),
        "distance_short_m": max(short_m, 0.0),
        "distance_tolerance_m": tolerance_m,
        "speed_error_max_kmh": float(np.max(err)) * KMH_PER_MPS,
        "speed_error_mean_kmh": float(np.mean(err)) * KMH_PER_MPS,
        "behind_s": float(np.sum(dt[lag > LAG_S])),
        "lag_max_s": float(lag[worst]) if len(lag) else 0.0,
        "lag_max_at_s": float(t[worst]) if len(t) else 0.0,
        "lag_max_at_m": float(s[worst]) if len(s) else 0.0,
        "lag_end_s": float(lag[-1]) if len(lag) else 0.0,
        "trace_over_vmax_kmh": max(float(over[k_over]), 0.0) * KMH_PER_MPS,
        "trace_over_vmax_at_s": float(tt[k_over]),
        "followed": short_m <= tolerance_m and not too_fast,
    }
    return out


def trace_verdict(f: dict) -> str:
    """One line on a trace not followed (``trace_following``), or '' if it was."""
    if f["followed"]:
        return ""
    if f["trace_over_vmax_kmh"] > VMAX_MARGIN_MPS * KMH_PER_MPS:
        return (f"trace not followed: at t = {f['trace_over_vmax_at_s']:.1f} s the trace asks "
                f"{f['trace_over_vmax_kmh']:.1f} km/h more than the locomotive's maximum speed")
    return (f"trace not followed: the train ends {f['distance_short_m']:.1f} m short of the trace's "
            f"{f['trace_distance_m']:.0f} m (tolerance {f['distance_tolerance_m']:.1f} m); its largest lag was "
            f"{f['lag_max_s']:.1f} s at t = {f['lag_max_at_s']:.1f} s, {f['lag_max_at_m']:.0f} m along")

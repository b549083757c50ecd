"""A duty as it really happens, against the duty as planned: for controllers that plan on a preview.

Each function returns a new ``Duty`` (its name suffixed) and leaves the planned one untouched; a
predictive controller is built on the planned duty and run on the perturbed one.

* ``heavier_train``: every hauled load heavier by a factor (default +20 %); the locomotive is unchanged,
  a light-engine movement stays light.
* ``longer_dwells``: every dwell, the first one included, longer by a factor (default +50 %).
* ``extra_stop``: an unplanned stop (default 120 s) halfway along the longest movement, where the plan
  has the train running; both halves keep the movement's speed limits, grades, curves and train.

And one model switch in the same form: ``straightened``, the duty with its curves ignored (every radius
straight), the old behaviour before curve resistance (``sim.components.vehicle.curve_force_N``), for a
sensitivity run without editing the duty file (where ``track.curve = []`` does the same).
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from sim.cases.duties import KIND_TRACE, Duty


def _renamed(duty: Duty, suffix: str, what: str, arrays) -> Duty:
    return replace(duty, name=f"{duty.name}+{suffix}", title=f"{duty.title} ({what})", arrays=arrays)


def heavier_train(duty: Duty, factor: float = 1.2) -> Duty:
    a = duty.arrays
    return _renamed(duty, "heavier", f"hauled mass x{factor:g}", a._replace(move_wagon_kg=a.move_wagon_kg * factor,
                                                            trace_wagon_kg=a.trace_wagon_kg * factor))


def longer_dwells(duty: Duty, factor: float = 1.5) -> Duty:
    a = duty.arrays
    if a.kind == KIND_TRACE:
        raise ValueError(f"duty {duty.name!r} is a speed trace: its dwells are in the trace itself")
    return _renamed(duty, "longer-dwells", f"dwells x{factor:g}", a._replace(start_dwell_s=a.start_dwell_s * factor,
                                                            move_dwell_s=a.move_dwell_s * factor))


def _split_segments(offset, seg_s, seg_v, m, s_mid):
    """Segments of movement ``m`` up to ``s_mid`` for the first half; all of them for the second."""
    lo, hi = offset[m], offset[m + 1]
    first = [j for j in range(lo, hi) if j == lo or seg_s[j] < s_mid]
    parts_s = [seg_s[:lo], seg_s[first], seg_s[lo:hi], seg_s[hi:]]
    parts_v = [seg_v[:lo], seg_v[first], seg_v[lo:hi], seg_v[hi:]]
    counts = np.diff(offset)
    counts = np.concatenate([counts[:m], [len(first), hi - lo], counts[m + 1:]])
    return np.concatenate(parts_s), np.concatenate(parts_v), np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)


def extra_stop(duty: Duty, dwell_s: float = 120.0) -> Duty:
    a = duty.arrays
    if a.kind == KIND_TRACE:
        raise ValueError(f"duty {duty.name!r} is a speed trace: it cannot get an extra stop")
    starts = np.concatenate([[0.0], a.move_s_end_m[:-1]])
    lengths = a.move_s_end_m - starts
    m = int(np.argmax(lengths))
    s_mid = starts[m] + 0.5 * lengths[m]
    x_mid = a.move_x_start_m[m] + a.move_dir[m] * 0.5 * lengths[m]

    def twice(arr, first=None):
        head = arr[m] if first is None else first
        return np.concatenate([arr[:m], [head, arr[m]], arr[m + 1:]]).astype(arr.dtype)

    lim_s, lim_v, lim_off = _split_segments(a.lim_offset, a.lim_s_m, a.lim_v_mps, m, s_mid)
    grd_s, grd_v, grd_off = _split_segments(a.grd_offset, a.grd_s_m, a.grd_permille, m, s_mid)
    crv_s, crv_r, crv_off = _split_segments(a.crv_offset, a.crv_s_m, a.crv_radius_m, m, s_mid)
    arrays = a._replace(
        move_s_end_m=np.concatenate([a.move_s_end_m[:m], [s_mid], a.move_s_end_m[m:]]),
        move_x_start_m=np.concatenate([a.move_x_start_m[:m + 1], [x_mid], a.move_x_start_m[m + 1:]]),
        move_dir=twice(a.move_dir), move_cap_mps=twice(a.move_cap_mps),
        move_dwell_s=twice(a.move_dwell_s, dwell_s), move_wagon_kg=twice(a.move_wagon_kg),
        move_wagon_type=twice(a.move_wagon_type), move_wagons=twice(a.move_wagons),
        lim_offset=lim_off, lim_s_m=lim_s, lim_v_mps=lim_v, grd_offset=grd_off, grd_s_m=grd_s, grd_permille=grd_v,
        crv_offset=crv_off, crv_s_m=crv_s, crv_radius_m=crv_r)
    return _renamed(duty, "extra-stop", f"unplanned {dwell_s:g} s stop at {s_mid:.0f} m", arrays)


def straightened(duty: Duty) -> Duty:
    """The duty on straight track: every curve radius 0, so no curve resistance (module docstring)."""
    a = duty.arrays
    return _renamed(duty, "straight", "curves ignored", a._replace(crv_radius_m=np.zeros_like(a.crv_radius_m),
                                                                   trace_curve_radius_m=np.zeros_like(
                                                                       a.trace_curve_radius_m)))


PERTURBATIONS = {"heavier": heavier_train, "extra-stop": extra_stop, "longer-dwells": longer_dwells}


def perturbed(duty: Duty, *names: str) -> Duty:
    """``duty`` with each perturbation of ``names`` (``PERTURBATIONS``) applied in turn; an unknown name is a
    ValueError naming the known ones."""
    for name in names:
        if name not in PERTURBATIONS:
            raise ValueError(f"unknown perturbation {name!r} (known: {', '.join(PERTURBATIONS)})")
        duty = PERTURBATIONS[name](duty)
    return duty

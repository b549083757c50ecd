"""Traces followed and checked, and time lost defined once (``sim.following``): hand-made traces and stop
schedules whose answers are known without the simulator."""
import math

import numpy as np
import pytest

from ems.registry import make_controller
from sim.cases.duties import load_duty
from sim.following import duty_delay_s, stop_delays, trace_distance_m
from sim.simulator import simulate
from tests.conftest import CASES


def _trace(path, t, kmh, extra=None):
    cols = {"time_s": t, "speed_kmh": kmh, **(extra or {})}
    lines = [",".join(cols)] + [",".join(repr(float(c[i])) for c in cols.values()) for i in range(len(t))]
    path.write_text("\n".join(lines) + "\n")
    return load_duty(path)


def test_stop_delays_by_hand():
    """Ideal arrivals 100, 300, 500 s; actual 110, 330, 530 s: latenesses 10, 30, 30 s, so the stops add
    10, 20 and 0 s and the duty ends 30 s late (the running total would say 70 s). A train that arrives
    early (round-off of the ideal schedule) loses nothing and adds no negative delay; an unreached stop is
    an infinite delay; the end delay never exceeds the run's duration."""
    d = stop_delays([100.0, 300.0, 500.0], [110.0, 330.0, 530.0])
    assert [a for _, a in d] == [10.0, 20.0, 0.0] and duty_delay_s(d, 600.0) == 30.0
    early = stop_delays([100.0, 300.0], [99.9, 299.8])
    assert [a for _, a in early] == [0.0, 0.0] and duty_delay_s(early, 400.0) == 0.0
    assert math.isinf(duty_delay_s(stop_delays([100.0, 300.0], [110.0, -1.0]), 400.0))
    assert duty_delay_s(stop_delays([100.0], [5000.0]), 1000.0) == 1000.0


def test_time_lost_of_a_limited_run_is_its_end_delay(loco744):
    """The diesel 744 on duty 5 (power-limited starts): time lost is the last stop's lateness, within the
    run's duration, and the worst stop named is one whose own delay is the largest."""
    r = simulate(loco744, load_duty(CASES / "duties" / "duty5.toml"), make_controller("conventional", loco744))
    s = r.summary()
    delays = r.delays()
    assert s["time_lost_s"] == pytest.approx(max(delays[-1][3], 0.0))
    assert 0.0 < s["time_lost_s"] <= s["duration_s"]
    worst = max(delays, key=lambda d: d[4])
    assert s["time_lost_where"].startswith(f"move {worst[0]}:")
    assert sum(d[4] for d in delays) >= s["time_lost_s"] - 1e-9


def test_trace_distance_is_the_integral_of_the_linear_speed():
    """0 -> 10 m/s in 10 s then 10 s at 10 m/s: 50 m, then 150 m; half-way up the ramp 12.5 m."""
    t, v = [0.0, 10.0, 20.0], [0.0, 10.0, 10.0]
    assert trace_distance_m(t, v, [5.0, 10.0, 20.0]) == pytest.approx([12.5, 50.0, 150.0], rel=1e-12)


def test_a_trace_stop_on_a_grade_draws_no_traction(hybrid744, tmp_path):
    """A stop of 180 s on 8 permille whose logged speed is 1e-16 km/h (float noise of a measured trace, or a
    braking step's round-off) is a stand: no tractive force, speed exactly 0, not counted as moving."""
    t = np.arange(0.0, 400.0, 1.0)
    kmh = np.maximum(np.interp(t, [0, 30, 60, 90, 270, 300, 330, 399], [0, 10, 10, 0, 0, 10, 0, 0]), 1e-16)
    duty = _trace(tmp_path / "stop.csv", t, kmh, {"grade_permille": np.full_like(t, 8.0),
                                                   "mass_t": np.full_like(t, 300.0)})
    r = simulate(hybrid744, duty, make_controller("battery-preferred", hybrid744))
    s, se = r.summary(), r.series
    stand = (se["t_s"] > 95.0) & (se["t_s"] < 265.0)
    assert np.all(se["F_trac_N"][stand] == 0.0) and np.all(se["v_mps"][stand] == 0.0)
    assert s["moving_s"] < 400.0 - 170.0
    assert s["completed"] and s["trace_following"]["followed"] and s["time_lost_s"] == 0.0


def test_a_trace_faster_than_the_locomotive_fails_with_place_and_excess(hybrid744, tmp_path):
    """A trace at 120 km/h for a locomotive of 80 km/h: followed at 80 km/h, not completed, and the status
    says when and by how much (40 km/h) the trace is too fast."""
    t = np.arange(0.0, 400.0, 1.0)
    duty = _trace(tmp_path / "fast.csv", t, np.interp(t, [0, 100, 300, 399], [0, 120, 120, 0]))
    r = simulate(hybrid744, duty, make_controller("battery-preferred", hybrid744))
    s = r.summary()
    vmax_kmh = hybrid744.loco.max_speed_mps * 3.6
    assert not s["completed"] and s["max_speed_kmh"] <= vmax_kmh + 1e-6
    assert "more than the locomotive's maximum speed" in s["status"]
    assert s["trace_following"]["trace_over_vmax_kmh"] == pytest.approx(120.0 - vmax_kmh, abs=1e-6)


def test_a_trace_too_heavy_to_follow_ends_short_and_not_completed(loco744, tmp_path):
    """2500 t at 40 km/h up 10 permille is beyond the 744's engine (the grade force alone is 245 kN, 2.7 MW
    at 40 km/h): the train falls behind, ends short by far more than the tolerance, is not completed, and
    its lag is reported as time lost."""
    t = np.arange(0.0, 600.0, 1.0)
    duty = _trace(tmp_path / "heavy.csv", t, np.interp(t, [0, 120, 480, 599], [0, 40, 40, 0]),
                  {"grade_permille": np.full_like(t, 10.0), "mass_t": np.full_like(t, 2500.0)})
    s = simulate(loco744, duty, make_controller("conventional", loco744)).summary()
    f = s["trace_following"]
    assert not s["completed"] and "short of the trace's" in s["status"]
    assert f["distance_short_m"] > f["distance_tolerance_m"] and f["behind_s"] > 0.0
    assert 0.0 < s["time_lost_s"] <= s["duration_s"]

"""Whole-plant runs: energy balance, stops, the conventional rule, an infeasible duty."""

import numpy as np
import pytest

from ems.rules.conventional import Conventional
from sim.cases.duties import load_duty
from sim.control import (
    N_SETPOINT,
    SP_FINISHED,
    SP_ON,
    SP_REQUEST,
    NoParameters,
)
from sim.simulator import simulate
from tests.conftest import CASES, DUTIES, write_duty


@pytest.fixture(scope="module")
def duty5():
    return load_duty(CASES / "duties" / "duty5.toml")


@pytest.mark.parametrize("duty_path", DUTIES + [CASES / "duties" / "trace_example.csv"], ids=lambda p: p.stem)
@pytest.mark.parametrize("vehicle", ["loco744", "hybrid744"])
def test_energy_balance_closes_on_every_shipped_duty(request, vehicle, duty_path):
    """Every block passes on what the next receives; kinetic energy and battery energy are computed from
    speeds and SOC independently of the forces, so the balance is a real check. Required: 1e-9 (the sums
    of ~1e5 steps round at ~1e-12 relative; an engine start not booked in the rotor energy leaks 3e-5)."""
    v = request.getfixturevalue(vehicle)
    r = simulate(v, load_duty(duty_path), Conventional())
    s = r.summary()
    assert s["completed"], s["status"]
    assert s["energy_balance_rel"] < 1e-9
    bus = (r.series["P_gen_dc_W"] + r.series["P_batt_W"] - r.series["P_trac_dc_W"] - r.series["P_aux_W"]
           - r.series["P_res_W"])
    assert np.max(np.abs(bus)) < 1e-6 * 1e6  # DC-bus power balance every step, to a microwatt per MW


def test_train_stops_exactly_at_every_stop(loco744, duty5):
    """Braking with v^2 / (2 d) recomputed each step lands on the stop; the path position at each arrival
    equals the duty's stop position to 1 micrometre per kilometre (rounding of the summed distances)."""
    r = simulate(loco744, duty5, Conventional())
    s = r.series
    ends = duty5.arrays.move_s_end_m
    for m, t_arr in enumerate(r.arrivals):
        assert t_arr > 0, f"move {m} never arrived"
        k = int(np.argmin(np.abs(s["t_s"] - t_arr)))
        assert s["v_mps"][k] == 0.0
        assert s["s_m"][k] == pytest.approx(ends[m], rel=1e-9, abs=1e-6)


def test_paper_duty5_duration_diesel(loco744, duty5):
    """Paper: duty 5 lasts 85.9 min with the diesel 744. Our duty and train control give a duration within
    3 % (the duty is reconstructed from the paper's description, its figures are missing)."""
    s = simulate(loco744, duty5, Conventional()).summary()
    assert s["duration_s"] / 60 == pytest.approx(85.9, rel=0.03)
    assert s["moving_share"] < 0.6  # paper: a shunter idles more than 40 % of its time


LONG_DWELL = """
[track]
grade = [[0.0, 0.0]]
speed_limit = [[0.0, 30.0]]
[start]
dwell_s = 60
[[move]]
to_m = 400.0
dwell_s = 1200
[[move]]
to_m = 0.0
dwell_s = 30
"""


def test_conventional_idles_15_minutes_then_stops_and_restarts(loco744, tmp_path):
    """A 20-minute dwell: the engine idles 900 s from the arrival, stops, restarts at departure (one start);
    after the duty it idles 900 s more, then the run ends."""
    r = simulate(loco744, write_duty(tmp_path, LONG_DWELL), Conventional())
    s = r.series
    t_arr = r.arrivals[0]
    on = s["engine_on"]
    t = s["t_s"]
    assert on[(t > t_arr + 10) & (t < t_arr + 899)].min() == 1.0
    assert on[(t > t_arr + 901) & (t < t_arr + 1199)].max() == 0.0
    assert on[(t > t_arr + 1201) & (t < r.arrivals[1])].min() == 1.0
    summ = r.summary()
    assert summ["engine_starts"] == 1
    assert summ["after_duty_s"] == pytest.approx(900.0, abs=0.2)
    # stopped engine: speed decays by friction (never negative), no fuel
    off = on == 0
    assert np.all(s["n_eng_rpm"][off] >= 0) and np.all(s["fuel_rate_kgps"][off] == 0)


def test_power_shortage_shows_as_time_lost(loco744, duty5):
    """The 744's engine ramp and power limit delay heavy starts: time lost is positive and named."""
    s = simulate(loco744, duty5, Conventional()).summary()
    assert s["time_lost_s"] > 0 and s["traction_limited_s"] > 0
    assert s["time_lost_where"].startswith("move ")


def test_repeated_runs_are_identical(hybrid744, duty5):
    a = simulate(hybrid744, duty5, Conventional())
    b = simulate(hybrid744, duty5, Conventional())
    assert np.array_equal(a.data, b.data)


def test_log_every_keeps_the_totals(hybrid744, duty5):
    """Logging every 10th step changes only the log, not the physics."""
    full = simulate(hybrid744, duty5, Conventional())
    thin = simulate(hybrid744, duty5, Conventional(), log_every=10)
    assert thin.summary()["fuel_kg"] == full.summary()["fuel_kg"]
    assert len(thin.data) == pytest.approx(len(full.data) / 10, abs=2)


def test_reversal_turns_the_grade_and_returns_the_potential_energy(loco744, tmp_path):
    """Up 500 m of a 10 per mille grade and back: the grade force pushes against the train going up and
    with it coming down, and the potential energy over the round trip is zero (to 1e-9 of m g h =
    74 t * 9.81 * 5 m = 3.63 MJ)."""
    d = write_duty(tmp_path, """
[track]
grade = [[0.0, 10.0]]
speed_limit = [[0.0, 20.0]]
[start]
dwell_s = 5
[[move]]
to_m = 500.0
dwell_s = 5
[[move]]
to_m = 0.0
dwell_s = 5
""")
    r = simulate(loco744, d, Conventional())
    s = r.series
    up = (s["move"] == 0) & (s["v_mps"] > 0)
    down = (s["move"] == 1) & (s["v_mps"] > 0)
    assert np.all(s["F_grade_N"][up] > 0) and np.all(s["F_grade_N"][down] < 0)
    assert s["x_m"][-1] == pytest.approx(0.0, abs=1e-6)
    pot = r.energy_balance()["terms_kWh"]["potential"] * 3.6e6
    assert abs(pot) < 1e-9 * 74e3 * 9.81 * 5.0


class _ConstantSetPoint:
    """A Python set-point controller: engine on at a fixed request; done when the duty is."""
    name, control_dt_s = "setpoint", 1.0

    def __init__(self, p_W):
        self.p_W, self.calls = p_W, 0

    def parameters(self):
        return NoParameters()

    def initial_state(self):
        return np.zeros(N_SETPOINT)

    def engine_on_at_start(self):
        return True

    def update(self, state, cs):
        from sim.state import S_DUTY_DONE
        self.calls += 1
        cs[SP_ON], cs[SP_REQUEST], cs[SP_FINISHED] = 1.0, self.p_W, state[S_DUTY_DONE]


def test_set_point_controller_runs_python_every_control_step(hybrid744, duty5):
    """The Python hook: called once per control step of 1 s, and the run equals the compiled plan follower
    with the same constant plan (no SOC correction to speak of: tau = 1e30 s; no traction cap) to rounding."""
    from ems.optimal.plan_follower import PlanFollower
    c = _ConstantSetPoint(60e3)
    a = simulate(hybrid744, duty5, c)
    n = int(a.summary()["duration_s"]) + 2
    plan = PlanFollower(1.0, np.ones(n), np.full(n, 60e3), np.full(n + 1, 0.5), hybrid744.battery.capacity_J, 1e9,
                        np.full(n, 1e30), np.zeros(0), np.zeros(0), soc_tau_s=1e30)
    b = simulate(hybrid744, duty5, plan)
    assert c.calls == pytest.approx(a.steps / 10, abs=2)
    assert a.summary()["completed"] and b.summary()["completed"]
    # identical step by step up to the end of the duty; the set-point controller sees the end only at its
    # next control step, so its run may last up to 1 s longer
    end = b.summary()["duration_s"]
    ka, kb = (int(np.argmin(np.abs(r.series["t_s"] - end))) for r in (a, b))
    for ch in ("fuel_kg", "soc", "v_mps", "P_gen_dc_W"):
        assert a.series[ch][ka] == pytest.approx(b.series[ch][kb], rel=1e-9, abs=1e-9), ch
    assert 0.0 <= a.summary()["after_duty_s"] <= 1.0 + 1e-9
    assert len(a.data) == a.steps and a.summary()["energy_balance_rel"] < 1e-9


CURVE_DUTY = """
[track]
grade = [[0.0, 0.0]]
speed_limit = [[0.0, 20.0]]
curve = [[300.0, 500.0], [500.0, 0.0]]
[start]
dwell_s = 5
[[move]]
to_m = 800.0
hauled_t = 300.0
wagons = 6
wagon_type = "P4"
dwell_s = 5
[[move]]
to_m = 0.0
hauled_t = 300.0
wagons = 6
wagon_type = "P4"
dwell_s = 5
"""


def test_a_curve_at_constant_speed_needs_exactly_roeckls_force(loco744, tmp_path):
    """374 t (74 t + 300 t of coaches) cruising at 20 km/h on level track through a 500 m curve: the force asked
    for is the running resistance plus Roeckl's 650 / (500 - 55) = 1.4607 N/kN of the whole train's weight,
    374 * 9.81 * 1.4607 = 5359 N, and beside the curve the running resistance alone (a band of 0: the train
    cruises). Tolerance 1e-6 N: the cruise asks for an acceleration of a rounding error (1e-15 m/s^2 x 4e5 kg)."""
    duty = write_duty(tmp_path, CURVE_DUTY)
    cruising = loco744._replace(loco=loco744.loco._replace(coast_band_mps=0.0))
    s = simulate(cruising, duty, Conventional()).series
    f_hand = 374 * 9.81 * 650.0 / 445.0
    cruise = (s["mode"] == 4) & (s["move"] == 0)
    x0 = s["x_m"] - s["v_mps"] * 0.1      # position at the start of the step, where the radius is read
    inside, outside = cruise & (x0 >= 300.0) & (x0 < 500.0), cruise & ((x0 < 300.0) | (x0 >= 500.0))
    assert inside.sum() > 300 and outside.sum() > 300     # 200 m at 5.6 m/s: 36 s = 360 steps
    np.testing.assert_allclose(s["F_curve_N"][inside], f_hand, rtol=1e-12)
    np.testing.assert_allclose(s["F_req_N"][inside] - s["F_run_N"][inside], f_hand, atol=1e-6)
    assert np.all(s["F_curve_N"][outside] == 0.0)
    np.testing.assert_allclose(s["F_req_N"][outside], s["F_run_N"][outside], atol=1e-6)


def test_a_curve_resists_in_a_backward_movement_too(loco744, tmp_path):
    """There and back through the 500 m curve (x 300-500 m): both movements meet the curve on the same 200 m of
    track and book the same work, Roeckl's force times 200 m = 1.072 MJ each, to within one step's travel at
    each end of the curve (the radius is read at the start of a step: 2 x 0.56 m at 20 km/h, 0.6 %); the energy
    balance closes with the curve's account (1e-9, as on the shipped duties)."""
    duty = write_duty(tmp_path, CURVE_DUTY)
    r = simulate(loco744, duty, Conventional())
    s = r.series
    f_hand = 374 * 9.81 * 650.0 / 445.0
    dist = np.diff(np.concatenate([[0.0], s["s_m"]]))
    for m, x_in in ((0, s["x_m"] > 300.0), (1, s["x_m"] < 500.0)):
        rows = s["move"] == m
        work = np.sum((s["F_curve_N"] * dist)[rows])
        assert work == pytest.approx(f_hand * 200.0, rel=2 * 0.56 / 200.0)
        curved = rows & (s["curve_radius_m"] > 0)
        assert np.all(s["curve_radius_m"][curved] == 500.0)
    assert r.energy_balance()["terms_kWh"]["curve_resistance"] * 3.6e6 == pytest.approx(2 * f_hand * 200.0,
                                                                                         rel=2 * 0.56 / 200.0)
    assert r.summary()["energy_balance_rel"] < 1e-9
    from sim.cases.perturbations import straightened
    flat = simulate(loco744, straightened(duty), Conventional())
    assert np.all(flat.series["F_curve_N"] == 0.0) and flat.energy_balance()["terms_kWh"]["curve_resistance"] == 0.0


def test_the_starting_resistance_acts_on_the_start_only(loco744, tmp_path):
    """1.0 N/kN on locomotive and wagons fading out at 1 km/h: the first step of each start books
    374 * 9.81 * 1.0 = 3669 N above the running resistance, steps at or above 1 km/h nothing, and a train braking
    to a stop none (it is a breakaway resistance); the energy balance still closes (1e-9)."""
    duty = write_duty(tmp_path, CURVE_DUTY.replace("curve = [[300.0, 500.0], [500.0, 0.0]]\n", ""))
    def with_r0(r0):
        lo = loco744.loco._replace(start_resistance_N_per_kN=r0, start_fade_mps=1.0 / 3.6)
        return loco744._replace(loco=lo, wagons=loco744.wagons._replace(start_resistance_N_per_kN=r0))
    lo = with_r0(1.0).loco
    with_start = simulate(with_r0(1.0), duty, Conventional())
    plain = simulate(with_r0(0.0), duty, Conventional())   # the switch: the model without it
    s, p = with_start.series, plain.series
    first = np.flatnonzero((s["v_mps"] > 0) & (np.concatenate([[0.0], s["v_mps"][:-1]]) == 0.0))
    assert len(first) == 2
    np.testing.assert_allclose(s["F_run_N"][first] - p["F_run_N"][first], 374 * 9.81 * 1.0, rtol=1e-12)
    v0 = np.concatenate([[0.0], s["v_mps"][:-1]])
    fast_or_braking = (v0 >= 1.0 / 3.6) | (s["mode"] == 3)
    from sim.components.vehicle import running_resistance_N
    wagons = s["mass_kg"] - 74e3
    abc_p4 = loco744.wagons.resistance_N_per_kN[0]
    bare = np.array([running_resistance_N(v, 74e3, lo.resistance_N_per_kN, w, abc_p4) for v, w in zip(v0, wagons)])
    moving = s["v_mps"] > 0
    np.testing.assert_allclose(s["F_run_N"][fast_or_braking & moving], bare[fast_or_braking & moving], rtol=1e-12)
    assert with_start.summary()["energy_balance_rel"] < 1e-9

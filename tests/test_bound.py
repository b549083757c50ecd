"""The lower bound (``ems.optimal.bound``): its fuel estimate against the plant at every speed, a hand
calculation, and runs of the simulator that must never fall below the bound of their own trajectory."""
import numpy as np
import pytest

from ems.optimal.bound import lower_bound, run_bound
from ems.optimal.bound_demand import BoundDemand
from ems.optimal.envelopes import fuel_lines
from ems.registry import make_controller
from sim import xp_numpy
from sim.backend import on
from sim.cases.duties import load_duty
from sim.components import engine as eng_eq
from sim.components.genset import genset_at_speed
from sim.simulator import simulate
from tests.conftest import CASES


def test_fuel_estimate_below_the_generator_set_at_every_speed(hybrid744):
    """20 000 random steady points (speed in [idle, top], DC power up to the full-load torque's) of the plant's
    own generator-set equations (``genset_at_speed``) burn at least the estimate: it is proved for every
    speed, so no tolerance beyond float rounding (1e-12 kg/s)."""
    eng, gen = hybrid744.engine, hybrid744.generator
    fl = fuel_lines(hybrid744, 0.1)
    rng = np.random.default_rng(7)
    w = rng.uniform(eng.idle_speed_radps, eng.max_speed_radps, 20000)
    m_max = on(eng_eq.max_torque_Nm, xp_numpy)(w, eng)
    p_dc = rng.uniform(0.0, 1.0, w.size) * fl.p_max_W
    fuel, torque, _ = on(genset_at_speed, xp_numpy)(w, p_dc / gen.rectifier_efficiency, eng, gen)
    ok = torque <= m_max
    estimate = np.max(fl.a[None, :] + fl.c[None, :] * p_dc[:, None], axis=1)
    assert ok.sum() > 10000
    assert np.all(fuel[ok] >= estimate[ok] - 1e-12)


def test_bound_of_standing_with_aux_is_the_hand_calculation(hybrid744):
    """Ten minutes standing with 20 kW of aux, a loss-free battery, ending at the start SOC: the engine must
    make the aux energy good, so the bound is that energy at the least fuel per net kWh of a running engine,
    ``min_P F(P) / (P - c0 - c1 P)`` (its own cooling ``c0 + c1 P`` taken off). To 0.2 %: the price is found
    by bisection to 0.01 % and the one-step lag of the cooling moves one step's fan energy."""
    bat = hybrid744.battery._replace(cell_resistance_ohm=1e-12)
    veh = hybrid744._replace(battery=bat)
    n, dt, aux_W = 6000, 0.1, 20e3
    dem = BoundDemand(d_W=np.zeros(n), a_W=np.full(n, aux_W), compressor_J=0.0, soc0=bat.soc_initial,
                      soc_end=bat.soc_initial, soc_lo=bat.soc_min, soc_hi=bat.soc_max, sim_dt_s=dt,
                      trajectory="standing", steps=n)
    b = lower_bound(veh, dem)
    fl = fuel_lines(veh, dt)
    aux, eng = veh.aux, veh.engine
    c1 = (aux.eng_fan_max_W - aux.eng_fan_min_W) / eng.rated_power_W * min(1.0, eng.rated_power_W / fl.p_max_W)
    p = np.linspace(30e3, fl.p_max_W, 20001)
    f = np.max(fl.a[None, :] + fl.c[None, :] * p[:, None], axis=1)
    hand = aux_W * n * dt * np.min(f / (p - aux.eng_fan_min_W - c1 * p))
    assert b.lower_bound_kg == pytest.approx(hand, rel=2e-3)
    assert not b.certified and b.not_proved


@pytest.fixture(scope="module")
def short_duty(tmp_path_factory):
    from tests.test_nlp import SHORT
    path = tmp_path_factory.mktemp("bound") / "short.toml"
    path.write_text(SHORT)
    return load_duty(path)


RULE_OPTIONS = [
    ("battery-preferred", {}), ("battery-preferred", {"soc_end": 0.7}), ("battery-preferred", {"soc_start": 0.9}),
    ("diesel-preferred", {}), ("diesel-preferred", {"min_on_s": 300.0}),
]


def test_no_run_below_the_bound_of_its_own_trajectory(hybrid744, short_duty):
    """Rule runs with several options on a short round trip and on duty 2: each burns at least the bound of
    its own trajectory and end SOC (the bound holds for every split of that trajectory, the run's own
    included). No tolerance: the bound's estimates are all below the plant's figures. A wider search (rules
    and MPC options over all duties, over 100 runs) is ``benchmarks/bound_validity.py``."""
    duty2 = load_duty(CASES / "duties" / "duty2.toml")
    for duty, runs in ((short_duty, RULE_OPTIONS), (duty2, RULE_OPTIONS[::3])):
        for name, options in runs:
            r = simulate(hybrid744, duty, make_controller(name, hybrid744, **options))
            b = run_bound(r)
            assert r.summary()["fuel_kg"] >= b.lower_bound_kg, (duty.name, name, options, b.lower_bound_kg)


def test_a_run_that_empties_the_battery_has_a_bound_of_its_own(hybrid744):
    """Battery-preferred with ``soc_end = 0.7`` on duty 5 never starts the engine: the bound of its trajectory
    at its own (lower) end SOC is zero, and at the start SOC it is the reference trajectory's (the same rule's
    driving up to the duty's end: the run has no after-duty charge, so the two differ only where the engine's
    absence changed a power limit; 0.1 %)."""
    from ems.optimal.bound import reference_bound
    from ems.optimal.demand import reference_run
    duty = load_duty(CASES / "duties" / "duty5.toml")
    r = simulate(hybrid744, duty, make_controller("battery-preferred", hybrid744, soc_end=0.7))
    assert r.summary()["fuel_kg"] == 0.0
    assert run_bound(r).lower_bound_kg == pytest.approx(0.0, abs=1e-9)
    at_start = run_bound(r, soc_end=hybrid744.battery.soc_initial).lower_bound_kg
    assert at_start == pytest.approx(reference_bound(reference_run(hybrid744, duty)).lower_bound_kg, rel=1e-3)


def test_the_step_minimum_is_exact(hybrid744):
    """``_on_cost``'s least cost of a running step against a grid of 40 001 powers, for 2 000 random bus
    demands and cooling prices at four prices of energy: never above the grid's least (it is exact, so any
    excess is a missed candidate and an invalid bound; 1e-15 kg/s is float rounding)."""
    from ems.optimal.bound import _Battery, _on_cost, _vertices
    bt, fl = _Battery(hybrid744.battery), fuel_lines(hybrid744, 0.1)
    xv, yv = _vertices(fl)
    rng = np.random.default_rng(0)
    b0, c1s = rng.uniform(-1.5e6, 1.5e6, 2000), rng.uniform(0.0, 3e-9, 2000)
    p = np.linspace(0.0, fl.p_max_W, 40001)[None, :]
    for lam in (0.0, 2e-8, 6e-8, 1e-7):
        cost, _, _ = _on_cost(b0, lam, bt, xv, yv, c1s)
        b = b0[:, None] - p
        grid = np.interp(p, xv, yv) + c1s[:, None] * p + lam * bt.internal(np.maximum(b, bt.b_lo))
        grid = np.where(b <= bt.b_hi, grid, np.inf).min(axis=1)
        assert np.array_equal(np.isfinite(cost), np.isfinite(grid))
        ok = np.isfinite(grid)
        assert np.all(cost[ok] <= grid[ok] + 1e-15)


def test_the_engine_state_recursion_matches_enumeration():
    """``_ramp_states`` on random costs of 10 steps (off after off / after on; on in its first, second and
    later steps) against all 1 024 on/off sequences priced by hand."""
    import itertools

    from ems.optimal.bound import _ramp_states
    rng = np.random.default_rng(3)
    n, m = 10, 3
    c_off, c_on = rng.uniform(0, 1, (n, 2)), rng.uniform(0, 1, (n, m))
    best = np.inf
    for seq in itertools.product((0, 1), repeat=n):
        total, run = 0.0, 0
        for k, u in enumerate(seq):
            prev = seq[k - 1] if k else 0
            run = run + 1 if u else 0
            total += c_on[k, min(run, m) - 1] if u else c_off[k, prev]
        best = min(best, total)
    total, state = _ramp_states(c_off, c_on)
    assert total == pytest.approx(best, rel=1e-12)
    assert state.shape == (n,)

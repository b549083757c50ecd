"""The fuel-optimal split (``ems.optimal.nlp``): an analytic optimum, the envelope against the plant, every duty
against the rules, and the replay of every plan in the simulator."""

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from ems.optimal.casadi_plant import plant_functions
from ems.optimal.demand import Demand
from ems.optimal.jit import JIT_FUNCTIONS, compiler_available
from ems.optimal.nlp import (
    NlpError,
    NlpOptions,
    SplitProblem,
    optimize,
    start_fuel_kg,
)
from ems.optimal.optimize import plan_and_replay
from ems.optimal.plan_follower import FUEL_TOL, SOC_TOL
from sim.cases.duties import load_duty
from tests.conftest import one_string


def test_equal_marginal_cost_gives_a_constant_engine_power(hybrid744):
    """Hand calculation. With a quadratic fuel curve f(P) = a + b P + c P^2, a loss-free battery with a flat
    open-circuit voltage (so stored energy is terminal energy) and no bound active, the optimum has equal
    marginal fuel cost f'(P_k) in every interval, hence one constant engine power however the demand varies:
    the battery covers the difference. The energy balance over the horizon then fixes it:
    sum(D_k + A_k + fan(P)) - N P = dE / dt, with the engine-cooling aux linear in P (fan = c0 + c1 P)."""
    bat = hybrid744.battery._replace(cell_resistance_ohm=1e-12, ocv_cell_V=np.full(9, 2.3))
    veh = hybrid744._replace(battery=bat)
    n, dt = 120, 1.0
    t = np.arange(n) * dt
    demand = 60e3 + 40e3 * np.sin(2 * np.pi * t / 60.0)   # 20 to 100 kW [W]; the engine stays below its
    # first-interval ramp (100 kW), so no bound is active
    aux = np.full(n, 10e3)
    dem = Demand(dt_s=dt, t_s=t, p_trac_W=demand, p_aux_base_W=aux, p_trac_max_W=demand, v_mps=np.ones(n),
                 duration_s=n * dt, reference={})
    f = plant_functions(veh, dt)
    x = ca.SX.sym("p")
    a, b, c = 5e-4, 5e-8, 2e-14     # kg/s, kg/J, kg/(J W): a convex, smooth curve
    f = f._replace(fuel_convex=ca.Function("quad", [x], [a + b * x + c * x * x]))
    soc_end = bat.soc_initial - 0.001
    prob = SplitProblem(veh, dem, NlpOptions(soc_end=soc_end, jit=False), functions=f)
    x_opt, info = prob.solve("fixed", prob.initial_guess(), on=np.ones(n), q_lb=np.zeros(n))
    p = prob.unpack(x_opt, np.ones(n))[0]
    # hand: fan(P) = engine_aux(1, a_m + b_m P) is linear in P
    a_m, b_m = f.p_mech_line
    c0 = float(f.engine_aux(1.0, a_m))
    c1 = float(f.engine_aux(1.0, a_m + b_m * 1e5) - c0) / 1e5
    de = 0.001 * bat.capacity_J
    p_hand = (np.sum(demand + aux) + n * c0 - de / dt) / (n * (1.0 - c1))
    # IPOPT's tolerance 1e-6 on scaled quantities and the tie-breaking term (which does not move a constant
    # optimum whose level the energy balance fixes): 0.01 % of the power
    assert np.allclose(p, p_hand, rtol=1e-4), (p.min(), p.max(), p_hand)
    assert float(prob.unpack(x_opt, np.ones(n))[5][0]) == pytest.approx(n * dt * (a + b * p_hand + c * p_hand ** 2),
                                                                          rel=1e-4)


def test_fuel_envelope_is_the_plant_where_plans_run(hybrid744):
    """The NLP's convex fuel curve against the generator set's own equations, up to the plan's ceiling (97 % of
    the maximum, 376 kW): never above them by more than 0.05 % (chords between the envelope's vertices and
    the softplus corners), so a relaxation; equal to them within 0.05 % from the contact point up; the engine
    within its maximum torque all the way."""
    f = plant_functions(hybrid744, 1.0)
    p = np.linspace(0.0, f.p_max_W, 3000)
    true, _, _, _, margin = (np.asarray(v).ravel() for v in f.genset.map(len(p))(p))
    env = np.asarray(f.fuel_convex.map(len(p))(p)).ravel()
    below = p <= 0.97 * f.p_max_W
    assert np.all(env[below] <= true[below] * (1 + 5e-4))
    band = (p >= f.p_convex_W) & below
    assert np.max(np.abs(env[band] / true[band] - 1.0)) < 5e-4
    assert np.all(margin >= -1e-6)
    assert 150e3 < f.p_convex_W < 300e3  # the curve is concave where the operating line leaves idle speed


def test_start_fuel_is_the_rotor_spin_up(hybrid744):
    """Hand: J = 8.45 kg m2 (C15 0.75 + PMSG 7.7), idle 600 rpm to about 1300 rpm at the best point:
    0.5 J (136^2 - 63^2) = 61 kJ at about 40 % engine efficiency and 42.7 MJ/kg: about 3.6 g."""
    assert start_fuel_kg(hybrid744) == pytest.approx(3.6e-3, rel=0.15)


def _small_demand():
    """Four minutes of +-250 kW about 100 kW of traction and 15 kW of aux: three engine blocks."""
    n, dt = 240, 1.0
    t = np.arange(n) * dt
    trac = 250e3 * np.sin(2 * np.pi * t / 120.0) + 100e3
    return Demand(dt_s=dt, t_s=t, p_trac_W=trac, p_aux_base_W=np.full(n, 15e3), p_trac_max_W=np.maximum(trac, 0.0),
                  v_mps=np.ones(n), duration_s=n * dt, reference={})


@pytest.mark.skipif(not compiler_available(), reason="no C compiler for the JIT")
def test_jit_builds_outside_the_working_folder(hybrid744, tmp_path, monkeypatch):
    """The compiled NLP's sources and libraries live in a temporary folder of their own, gone with the
    problem, and nothing is written into the working folder, while solving or after; the plan is the one
    the JIT gave when it compiled in the working folder (fuel values of 2931b9e)."""
    monkeypatch.chdir(tmp_path)
    dem = _small_demand()
    prob = SplitProblem(hybrid744, dem, NlpOptions(jit=True))
    jit_dir = Path(prob._jit_dir.name)
    assert len(list(jit_dir.glob("*.so"))) == len(JIT_FUNCTIONS)     # every function IPOPT calls is compiled
    prob.solve("relaxed", prob.initial_guess())
    assert list(tmp_path.iterdir()) == []
    prob.release()
    assert not jit_dir.exists()
    plan = optimize(hybrid744, dem, NlpOptions(jit=True))
    assert list(tmp_path.iterdir()) == []
    assert plan.fuel_kg == pytest.approx(1.6930995906717503, rel=1e-9)
    assert plan.fuel_relaxed_kg == pytest.approx(1.645752514712855, rel=1e-9)
    assert (plan.iterations, plan.starts) == (65, 3)


def test_integer_plan_beats_both_rules_on_every_duty(plans, hybrid744):
    """At the same end SOC (the rules end at 95 % to within their charge cap; their fuel is corrected by the
    SOC difference, recharged in the simulator: ``ems.optimal.recharge.fuel_at_start_soc_kg``; the plan ends at
    the start SOC), the integer-feasible plan burns no more than either rule; and the relaxation no more than
    the integer plan."""
    from ems.optimal.recharge import fuel_at_start_soc_kg
    for name, (plan, _, report, rules) in plans.items():
        assert report["status"] in ("Solve_Succeeded", "Solved_To_Acceptable_Level"), name
        assert plan.soc[-1] == pytest.approx(hybrid744.battery.soc_initial, abs=1e-6)
        for rule, s in rules.items():
            corrected = fuel_at_start_soc_kg(hybrid744, s)
            assert plan.fuel_kg <= corrected, (name, rule, plan.fuel_kg, corrected)
        assert plan.fuel_relaxed_kg <= plan.fuel_kg, name


def test_replay_reproduces_every_plan(plans):
    """The plan follower at 0.1 s completes every duty within 1 % of the plan's fuel and 1 pp of its SOC."""
    for name, (_, replay, report, _) in plans.items():
        assert report["replay_completed"], name
        assert abs(report["replay_error_pct"]) <= 100 * FUEL_TOL, (name, report)
        assert report["replay_soc_max_dev_pp"] <= 100 * SOC_TOL, (name, report)
        assert replay.summary()["energy_balance_rel"] < 1e-9


SHORT = """name = "short"
[track]
grade = [[0.0, 0.0]]
speed_limit = [[0.0, 40.0]]
[start]
dwell_s = 30
[[move]]
to_m = 1500.0
hauled_t = 800
wagons = 20
dwell_s = 60
[[move]]
to_m = 0.0
hauled_t = 800
wagons = 20
dwell_s = 30
"""


def test_a_battery_too_small_is_a_clear_solver_error(hybrid744, tmp_path):
    """An 800 t train on a short round trip with a 17 kWh battery: no plan meets the demand and the
    terminal SOC, and the answer is IPOPT's status in one line, not a silently slower train."""
    path = tmp_path / "short.toml"
    path.write_text(SHORT)
    with pytest.raises(NlpError) as info:
        plan_and_replay(one_string(hybrid744), load_duty(path))
    assert info.value.status not in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    assert "\n" not in str(info.value) and "IPOPT" in str(info.value)


def test_cli_optimize_json_and_solver_error(tmp_path, capsys):
    """``ems optimize --json`` has the documented keys; a duty the plan cannot meet exits 1 with one line."""
    import json

    from ems.cli import main
    from tests.conftest import CASES
    path = tmp_path / "short.toml"
    path.write_text(SHORT)
    vehicle = CASES / "vehicles" / "hybrid744.toml"
    assert main(["optimize", "--vehicle", str(vehicle), "--duty", str(path), "--json", "--out", str(tmp_path)]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("fuel_kg", "fuel_relaxed_kg", "replay_fuel_kg", "status", "iterations", "solve_s", "steps",
                "soc_end", "rules"):
        assert key in out, key
    assert out["fuel_relaxed_kg"] <= out["fuel_kg"]
    assert (tmp_path / "hybrid744_short_nlp_plan.csv").stat().st_size > 1000
    assert (tmp_path / "hybrid744_short_nlp_vs_battery-preferred.png").stat().st_size > 1000
    small = tmp_path / "small.toml"
    small.write_text(vehicle.read_text().replace("strings_in_parallel = 12", "strings_in_parallel = 1")
                     .replace('file = "../engines/cat_c15.toml"', f'file = "{CASES / "engines" / "cat_c15.toml"}"'))
    assert main(["optimize", "--vehicle", str(small), "--duty", str(path)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "IPOPT" in err


def test_cli_simulate_with_the_nlp_strategy_runs_the_plan_follower(tmp_path, capsys):
    import json

    from ems.cli import main
    from tests.conftest import CASES
    path = tmp_path / "short.toml"
    path.write_text(SHORT)
    code = main(["simulate", "--vehicle", str(CASES / "vehicles" / "hybrid744.toml"), "--duty", str(path),
                 "--strategy", "nlp", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["completed"] and out["strategy"] == "nlp"
    assert out["fuel_kg"] == pytest.approx(out["plan"]["fuel_kg"], rel=FUEL_TOL)

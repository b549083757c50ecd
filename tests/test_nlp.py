"""The fuel-optimal split (``ems.optimal.nlp``): an analytic optimum, the envelope against the plant, the start
cost against a hand calculation, every duty against the rules and the DP, a noisy measured trace, 0.5-s
intervals, IPOPT's failure, and the replay of every plan in the simulator."""

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from ems.optimal.casadi_plant import plant_functions
from ems.optimal.demand import Demand, engine_aux_W, reference_demand
from ems.optimal.jit import compiler_available
from ems.optimal.nlp import NlpError, NlpOptions, SplitProblem, optimize
from ems.optimal.optimize import plan_and_replay
from ems.optimal.plan_follower import FUEL_TOL, SOC_TOL, PlanFollower, replay_report
from ems.optimal.split_problem import GOOD
from ems.optimal.start_cost import simulated_start, start_cost_kg, start_fuel_kg
from sim.cases.duties import load_duty
from sim.components.genset import best_charging_power_W, steady_points
from sim.simulator import simulate
from tests.conftest import CASES, one_string

REPLAY_TOL = 0.005   # replays within 0.5 % of their plans (issue 17's target)
NLP_DP_TOL = 0.005   # the NLP within 0.5 % of the DP, at the DP's grid tolerance (issue 17's target)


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
    # sim_dt_s = dt: the first interval's ramp cap is up dt (100 kW), as with a ramp in steps of the interval
    prob = SplitProblem(veh, dem, NlpOptions(soc_end=soc_end, jit=False, sim_dt_s=dt), functions=f)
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


def test_calibrated_start_cost_is_the_spin_up_plus_the_ramps_part_load(hybrid744):
    """The start cost the DP charges (``ems.optimal.start_cost``, from the simulator's generator-set stage)
    against a hand calculation. Hand: the spin-up (``start_fuel_kg``, 3.3 g) plus the ramp's running at part
    load. Along a straight fuel line f = f0 + b P through the no-load point (f0 = 0.77 g/s at 0 kW DC, the
    generator's drag at idle) and the best point, a ramp at ``up`` = 100 kW/s to P_best = 314 kW lasts
    T = P_best / up = 3.1 s and burns f0 T + b E for the energy E = P_best T / 2, which the best point would
    give for E (f0 + b P_best) / P_best = f0 T / 2 + b E: the ramp costs f0 T / 2 = 1.2 g more, 4.5 g in all.
    The simulator's figure is above it, by less than a quarter: its engine spins up during the ramp at part
    load (less efficient than at the best point), the fuel curve lies above the straight line below the
    envelope's contact point, its ramp starts a 0.1-s step late, and the engine cooling runs with it. The NLP
    carries the ramp in its intervals, so what is left for it is the spin-up, again within a quarter above."""
    eng, gen = hybrid744.engine, hybrid744.generator
    p_best = best_charging_power_W(eng, gen)
    f0 = steady_points(eng, gen, [0.0]).fuel_kgps[0]
    hand = start_fuel_kg(hybrid744) + f0 * (p_best / eng.ramp_up_Wps) / 2.0
    assert hand == pytest.approx(4.5e-3, rel=0.05)         # the figures quoted above, to their rounding
    assert hand <= start_cost_kg(hybrid744) <= 1.25 * hand
    for dt in (1.0, 0.5):
        assert start_fuel_kg(hybrid744) <= start_cost_kg(hybrid744, dt) <= 1.25 * start_fuel_kg(hybrid744)
    # the hold after the ramp is steady: a longer one adds steady running and nothing else
    best = steady_points(eng, gen, [p_best])
    per_joule = best.fuel_kgps[0] / (p_best - float(engine_aux_W(hybrid744, 1.0, best.p_mech_W[0])))
    excess = [f - e * per_joule for f, e in (simulated_start(hybrid744, p_best, h) for h in (20.0, 40.0))]
    assert excess[1] == pytest.approx(excess[0], abs=1e-6)   # 1 mg of 5 g: the steady state's rounding


def _small_demand():
    """Four minutes of +-250 kW about 100 kW of traction and 15 kW of aux: three engine blocks."""
    n, dt = 240, 1.0
    t = np.arange(n) * dt
    trac = 250e3 * np.sin(2 * np.pi * t / 120.0) + 100e3
    return Demand(dt_s=dt, t_s=t, p_trac_W=trac, p_aux_base_W=np.full(n, 15e3), p_trac_max_W=np.maximum(trac, 0.0),
                  v_mps=np.ones(n), duration_s=n * dt, reference={})


@pytest.mark.skipif(not compiler_available(), reason="no C compiler for the JIT")
def test_jit_builds_outside_the_working_folder(hybrid744, tmp_path, monkeypatch):
    """The compiled NLP's source and library live in a temporary folder of their own, gone with the problem,
    and nothing is written into the working folder, while solving or after; the compiled functions give the
    plan the symbolic ones give (1e-6: the same IPOPT path, the C code's operations in another order)."""
    monkeypatch.chdir(tmp_path)
    dem = _small_demand()
    prob = SplitProblem(hybrid744, dem, NlpOptions(jit=True))
    jit_dir = Path(prob.compiled.folder.name)
    x, _ = prob.solve("fixed", prob.initial_guess(), np.ones(dem.n))
    assert len(list(jit_dir.glob("*.so"))) == 1     # one library holds every function IPOPT calls
    assert list(tmp_path.iterdir()) == []
    prob.release()
    assert not jit_dir.exists()
    compiled = optimize(hybrid744, dem, NlpOptions(jit=True))
    assert list(tmp_path.iterdir()) == []
    symbolic = optimize(hybrid744, dem, NlpOptions(jit=False))
    assert compiled.status in GOOD and symbolic.status in GOOD
    assert compiled.fuel_kg == pytest.approx(symbolic.fuel_kg, rel=1e-6)
    assert compiled.starts == symbolic.starts


@pytest.mark.skipif(not compiler_available(), reason="no C compiler for the JIT")
def test_a_failed_compile_is_reported_and_the_symbolic_solver_used(hybrid744, monkeypatch):
    """A compiler that fails (here: an option it does not know) does not stop the NLP: the symbolic functions
    solve it, and the compiler's message is in the IPOPT stage's figures."""
    import ems.optimal.jit as jit
    monkeypatch.setattr(jit, "FLAGS", (*jit.FLAGS, "--no-such-option"))
    plan = optimize(hybrid744, _small_demand(), NlpOptions(jit=True))
    assert plan.status in GOOD and "compiling the NLP's functions failed" in plan.stages["ipopt"]["compile_error"]


def test_seeded_plan_beats_both_rules_on_every_duty(plans, hybrid744):
    """On every shipped duty IPOPT solves the DP-seeded problem (no fallback) and, at the same end SOC (the
    rules end at 95 % to within their charge cap; their fuel is corrected by the SOC difference, recharged in
    the simulator: ``ems.optimal.recharge.fuel_at_start_soc_kg``), the plan burns no more than either rule. There is
    no relaxed stage: ``fuel_relaxed_kg`` is None."""
    from ems.optimal.recharge import fuel_at_start_soc_kg
    for name, (plan, _, report, rules) in plans.items():
        assert report["status"] in GOOD and not plan.fallback, (name, report["status"])
        assert plan.soc[-1] == pytest.approx(hybrid744.battery.soc_initial, abs=1e-6)
        for rule, s in rules.items():
            corrected = fuel_at_start_soc_kg(hybrid744, s)
            assert plan.fuel_kg <= corrected, (name, rule, plan.fuel_kg, corrected)
        assert plan.fuel_relaxed_kg is None and report["fuel_relaxed_kg"] is None


def test_replay_reproduces_every_plan(plans):
    """The plan follower at 0.1 s completes every duty within 0.5 % of the plan's fuel (the issue's target;
    the start cost and the ramp in the plan are what makes it reachable) and 1 pp of its SOC."""
    for name, (_, replay, report, _) in plans.items():
        assert report["replay_completed"], name
        assert abs(report["replay_error_pct"]) <= 100 * REPLAY_TOL, (name, report)
        assert report["replay_soc_max_dev_pp"] <= 100 * SOC_TOL, (name, report)
        assert replay.summary()["energy_balance_rel"] < 1e-9


def _within_the_dp(plan, dp):
    """|NLP - DP| <= 0.5 % of the DP + the DP's grid tolerance, both at the start SOC (the NLP ends there)."""
    return abs(plan.fuel_kg - dp.fuel_soc_corrected_kg) <= NLP_DP_TOL * dp.fuel_soc_corrected_kg + dp.grid_tolerance_kg


def test_plan_is_within_the_dp_on_a_shipped_duty(plans, dp_duty6):
    """Duty 6 (the shortest): the DP-seeded NLP within 0.5 % of the DP at 1 s plus the DP's grid tolerance
    (601 against 1201 SOC points); and on every duty not more than 0.5 % above the DP whose sequence it
    solved (a one-sided check: the NLP's continuous powers may beat the DP's levels by more)."""
    plan = plans["duty6"][0]
    _, dp = dp_duty6
    assert dp.grid_tolerance_kg is not None and _within_the_dp(plan, dp), (plan.fuel_kg, dp.fuel_soc_corrected_kg,
                                                                           dp.grid_tolerance_kg)
    for name, (plan, _, _, _) in plans.items():
        seed = plan.seed_plan
        assert plan.fuel_kg <= (1 + NLP_DP_TOL) * seed.fuel_soc_corrected_kg, (name, plan.fuel_kg, seed.fuel_kg)


@pytest.fixture(scope="module")
def trace_runs(hybrid744, tmp_path_factory):
    """A noisy measured-looking trace made from duty 6's battery-preferred run (``sim.cases.traces``: speed
    noise, two pauses, each movement's mass off by up to 5 %), its NLP plan, the DP with its tolerance, and
    the plan's replay."""
    from ems.optimal.dp import solve
    from ems.registry import make_controller
    from sim.cases.traces import trace_from_run, write_trace
    source = simulate(hybrid744, load_duty(CASES / "duties" / "duty6.toml"), make_controller("battery-preferred",
                                                                                           hybrid744))
    path = write_trace(tmp_path_factory.mktemp("trace") / "shift.csv",
                       trace_from_run(source, seed=7, pauses=((600.0, 240.0), (2400.0, 420.0))))
    plan, replay, report = plan_and_replay(hybrid744, load_duty(path))
    return plan, replay, report, solve(hybrid744, plan.demand)


def test_plan_on_a_noisy_measured_trace(trace_runs):
    """A trace duty (followed in time, with its pauses and mass changes) is solved by IPOPT, within 0.5 % of
    the DP plus its tolerance, and replayed within 0.5 %."""
    plan, replay, report, dp = trace_runs
    assert replay.duty.arrays.kind != 0 and report["replay_completed"]
    assert plan.status in GOOD and not plan.fallback
    assert _within_the_dp(plan, dp), (plan.fuel_kg, dp.fuel_soc_corrected_kg, dp.grid_tolerance_kg)
    assert abs(report["replay_error_pct"]) <= 100 * REPLAY_TOL, report


YARD = """name = "yard"
[track]
grade = [[0.0, 0.0], [600.0, 1.0], [900.0, 0.0]]
speed_limit = [[0.0, 25.0]]
[start]
dwell_s = 60
[[move]]
to_m = 1200.0
hauled_t = 0
wagons = 0
dwell_s = 180
[[move]]
to_m = 100.0
hauled_t = 300
wagons = 6
dwell_s = 120
[[move]]
to_m = 900.0
hauled_t = 150
wagons = 3
dwell_s = 60
[[move]]
to_m = 0.0
hauled_t = 0
wagons = 0
dwell_s = 30
"""


@pytest.fixture(scope="module")
def yard(hybrid744, tmp_path_factory):
    """A 19-minute yard duty (couple 300 t, drop half, back light) and its reference demand at 1 s and 0.5 s."""
    path = tmp_path_factory.mktemp("yard") / "yard.toml"
    path.write_text(YARD)
    duty = load_duty(path)
    return duty, {dt: reference_demand(hybrid744, duty, dt) for dt in (1.0, 0.5)}


def test_plan_at_half_second_intervals(hybrid744, yard):
    """At 0.5-s intervals IPOPT solves the seeded problem; the plan is within 0.5 % of the 1-s plan of the
    same trajectory (halving the interval changes the decisions' resolution, not the physics), and its replay
    within 0.5 % of it."""
    duty, demands = yard
    plans = {dt: optimize(hybrid744, d) for dt, d in demands.items()}
    half = plans[0.5]
    assert half.status in GOOD and not half.fallback and half.steps == 2 * plans[1.0].steps
    assert half.fuel_kg == pytest.approx(plans[1.0].fuel_kg, rel=NLP_DP_TOL)
    report = replay_report(half, simulate(hybrid744, duty, PlanFollower.from_plan(half, hybrid744)))
    assert report["replay_completed"] and abs(report["replay_error_pct"]) <= 100 * REPLAY_TOL, report


def test_ipopt_failure_is_the_dp_plan_with_its_status(hybrid744, yard):
    """IPOPT stopped after two iterations: the result is the DP's own plan, with IPOPT's status in ``status``
    (not an exception), which the plan follower replays and the MPC takes as its terminal reference."""
    from ems.mpc.controller import mpc_for
    duty, demands = yard
    plan = optimize(hybrid744, demands[1.0], NlpOptions(max_iter=2))
    assert plan.fallback and plan.status == "dp-fallback: Maximum_Iterations_Exceeded"
    assert plan.stages["ipopt"]["status"] == "Maximum_Iterations_Exceeded"
    assert plan.fuel_kg == plan.seed_plan.fuel_kg and np.array_equal(plan.on, plan.seed_plan.on)
    result = simulate(hybrid744, duty, PlanFollower.from_plan(plan, hybrid744))
    assert result.completed
    mpc = mpc_for(hybrid744, duty, plan=plan)
    assert mpc.soc_reference(0.0) == pytest.approx(plan.soc[0] - mpc._rounding_offset)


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
    terminal SOC, and the answer is the solver's status in one line, not a silently slower train."""
    path = tmp_path / "short.toml"
    path.write_text(SHORT)
    with pytest.raises(NlpError) as info:
        plan_and_replay(one_string(hybrid744), load_duty(path))
    assert info.value.status not in GOOD
    assert "\n" not in str(info.value) and info.value.status in str(info.value)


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
                "soc_end", "rules", "dp_fuel_kg", "dp_s", "ipopt_s", "start_cost_kg", "fallback"):
        assert key in out, key
    assert out["fuel_relaxed_kg"] is None       # kept for the scripts that read it: no relaxed stage any more
    assert (tmp_path / "hybrid744_short_nlp_plan.csv").stat().st_size > 1000
    assert (tmp_path / "hybrid744_short_nlp_vs_battery-preferred.png").stat().st_size > 1000
    small = tmp_path / "small.toml"
    small.write_text(vehicle.read_text().replace("strings_in_parallel = 12", "strings_in_parallel = 1")
                     .replace('file = "../engines/cat_c15.toml"', f'file = "{CASES / "engines" / "cat_c15.toml"}"'))
    assert main(["optimize", "--vehicle", str(small), "--duty", str(path)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "NLP" in err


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

"""The optimisers' cost objective (``ems.optimal.objective``): its prices by hand, the DP's and the NLP's
optimum of it against the fuel optimum on the same grid, the engine sequence's energy check, the front's
dominance, and the command line's refusals."""
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from ems.optimal.demand import reference_demand
from ems.optimal.dp import DpOptions
from ems.optimal.dp import solve as dp_solve
from ems.optimal.nlp import NlpOptions
from ems.optimal.nlp import optimize as nlp_optimize
from ems.optimal.objective import FUEL, objective, proxy_wear_share, split_cost_kg
from ems.optimal.seed import start_for_energy
from ems.studies.wear_front import mark_dominated
from sim.cases.duties import load_duty
from sim.cases.economics import load_economics
from sim.cases.vehicles import load_vehicle
from sim.units import J_PER_KWH

VEHICLE = "cases/vehicles/hybrid744.toml"
ECON = "cases/economics/cz_2024.toml"
DUTY = "examples/short_duty.toml"
# the DP's figures on one grid: the forward pass from the exact start SOC reads the interpolated cost-to-go,
# so two optima on the same grid agree with the exchange argument only to about the grid's tolerance (0.3 %,
# ``DpOptions.tolerance_rel``)
GRID_REL = 3e-3


@pytest.fixture(scope="module")
def case():
    v = load_vehicle(VEHICLE)
    e = load_economics(ECON)
    return v, e, reference_demand(v, load_duty(DUTY), 1.0, sim_dt_s=0.1)


def test_prices_by_hand(case):
    """The shipped file: diesel 1.20 EUR/l and 3.24 kg CO2/l at 65 EUR/t, 0.835 kg/l: 1.6893 EUR/kg; the C15's
    403 kW at 0.01 EUR/h/kW: 4.03 EUR/h = 2.386 kg/h; the 207 kWh battery at 1000 EUR/kWh."""
    v, e, _ = case
    obj = objective("cost", v, e, wear_weight=2.0, wear_scale=0.5)
    price = (1.20 + 3.24 * 0.065) / 0.835
    assert obj.eur_per_kg == pytest.approx(price, rel=1e-12)
    assert obj.engine_kg_per_s * 3600.0 == pytest.approx(0.01 * 403 / price, rel=1e-12)
    battery_eur = v.battery.capacity_J / J_PER_KWH * 1000.0
    assert obj.wear_kg_per_share == pytest.approx(2.0 * 0.5 * battery_eur / price, rel=1e-12)
    assert not FUEL.prices_split and split_cost_kg(FUEL, [0.5, 0.6], [1.0], 1.0) == 0.0
    for bad in (dict(wear_weight=-1.0), dict(wear_weight=float("nan")), dict(wear_scale=0.0)):
        with pytest.raises(ValueError):
            objective("cost", v, e, **bad)
    with pytest.raises(ValueError, match="economics"):
        objective("cost", v, None)
    with pytest.raises(ValueError, match="ageing"):
        objective("cost", v._replace(battery_ageing=None), e)
    with pytest.raises(ValueError, match="objective"):
        objective("money", v, e)


def test_split_cost_of_a_hand_path(case):
    """An hour-scale cycle at 1 C (the reference rate: no C-rate excess): 0.1 of the capacity in over 360 s and
    out again moves 0.2 capacities, 0.1 full cycles' worth by the proxy: 0.1 / N_ref of the life (below it by
    the proxy's smoothing of 0.001 C, 1e-3 relative); with the engine on for all 720 s, its maintenance."""
    v, e, _ = case
    obj = objective("cost", v, e, wear_weight=1.0)
    up = 0.5 + np.arange(361) / 3600.0            # 1 C for 360 s in 1-s steps
    soc = np.concatenate([up, up[-2::-1]])
    share = 0.2 / (2.0 * v.battery_ageing.cycles_to_eol)
    assert proxy_wear_share(v, soc, 1.0) == pytest.approx(share, rel=2e-3)
    on = np.ones(len(soc) - 1)
    expected = share * obj.wear_kg_per_share + 720.0 * obj.engine_kg_per_s
    assert split_cost_kg(obj, soc, on, 1.0) == pytest.approx(expected, rel=2e-3)


@pytest.fixture(scope="module")
def dp_plans(case):
    v, e, demand = case
    opts = DpOptions(soc_points=601, grid_tolerance=False)
    weights = (1.0, 16.0)
    cost = {w: objective("cost", v, e, w) for w in weights}
    plans = {None: dp_solve(v, demand, opts)}
    plans.update({w: dp_solve(v, demand, replace(opts, objective=cost[w])) for w in weights})
    return plans, cost


def test_dp_cost_optimum_is_the_least_cost(dp_plans):
    """Each weight's plan costs no more, by its own objective, than the fuel optimum and the other weight's plan
    priced the same way (within the grid's tolerance); the fuel optimum burns no more fuel than either."""
    plans, cost = dp_plans
    for w, obj in cost.items():
        own = plans[w].objective_kg
        assert own == pytest.approx(plans[w].fuel_kg + split_cost_kg(obj, plans[w].soc, plans[w].on, 1.0), rel=1e-9)
        for other in plans.values():
            priced = other.fuel_kg + split_cost_kg(obj, other.soc, other.on, 1.0)
            assert own <= priced * (1.0 + GRID_REL)
        assert plans[None].fuel_kg <= plans[w].fuel_kg * (1.0 + GRID_REL)
    assert plans[None].objective_kg == plans[None].fuel_kg     # the fuel objective prices nothing else


def test_dp_wears_less_as_the_weight_grows(dp_plans):
    """Exchange argument: with J_w = F + w W minimal, w2 > w1 gives W(w2) <= W(w1) and F(w2) >= F(w1); on the
    grid within its tolerance. The proxy's wear (unweighted) of the plans' SOC paths."""
    plans, _ = dp_plans
    wear = {w: proxy_wear_share(load_vehicle(VEHICLE), p.soc, 1.0) for w, p in plans.items()}
    assert wear[16.0] <= wear[1.0] * (1.0 + 0.02)          # 2 %: the grid's error in the SOC path's variation
    assert wear[1.0] <= wear[None] * (1.0 + 0.02)
    assert plans[16.0].fuel_kg >= plans[1.0].fuel_kg * (1.0 - GRID_REL)


def test_nlp_solves_the_cost_objective(case):
    """The NLP of the cost objective (seeded by the DP of the same objective) solves, is not the DP's fallback,
    and moves less energy through the battery than the fuel optimum."""
    v, e, demand = case
    opts = NlpOptions(dp=DpOptions(soc_points=601, grid_tolerance=False))
    fuel = nlp_optimize(v, demand, opts)
    cost = nlp_optimize(v, demand, replace(opts, objective=objective("cost", v, e, 4.0)))
    assert cost.status in ("Solve_Succeeded", "Solved_To_Acceptable_Level"), cost.status
    assert proxy_wear_share(v, cost.soc, 1.0) < proxy_wear_share(v, fuel.soc, 1.0)
    assert cost.objective_kg > cost.fuel_kg >= fuel.fuel_kg * (1.0 - 0.005)   # 0.5 %: the NLP's own tolerance


def test_runs_start_early_enough_for_their_energy():
    """A run of 3 intervals at 100 W whose ramp gives 50, 75 and 100 (225 < 300) starts one interval earlier
    (50 + 75 + 100 + 100 = 325 >= 300); one with enough energy is left alone; one that meets the run before joins it."""
    on = np.array([0, 0, 0, 1, 1, 1, 0], dtype=bool)
    p = np.where(on, 100.0, 0.0)
    q_max = np.full(7, 100.0)
    assert start_for_energy(on, p, q_max, 50.0, 25.0).astype(int).tolist() == [0, 0, 1, 1, 1, 1, 0]
    assert start_for_energy(on, p / 2, q_max, 50.0, 25.0).tolist() == on.tolist()
    on2 = np.array([1, 0, 1, 1, 1, 0, 0], dtype=bool)
    out = start_for_energy(on2, np.where(on2, 100.0, 0.0), q_max, 50.0, 25.0)
    assert out.astype(int).tolist() == [1, 1, 1, 1, 1, 0, 0]


def test_dominated_points():
    rows = [{"replay_fuel_soc_corrected_kg": f, "battery_cycle_wear_share": w}
            for f, w in ((10.0, 5.0), (10.1, 4.0), (10.2, 4.5), (10.0, 5.0))]
    assert [r["dominated"] for r in mark_dominated(rows)] == [False, False, True, False]


@pytest.mark.parametrize("argv, message", [
    (["--wear-weight", "2"], "--wear-weight: only with --objective cost"),
    (["--objective", "cost", "--wear-front", "1,1"], "--wear-front must be 1 to 12 different weights"),
    (["--objective", "cost", "--wear-front", "1,x"], "--wear-front must be a number"),
    (["--objective", "cost", "--wear-weight", "-1"], "--wear-weight must be >= 0"),
    (["--method", "bound", "--objective", "cost"], "--objective: --method bound does not use it"),
    (["--objective", "cost", "--wear-front", "1", "--wear-weight", "3"], "give one or the other"),
])
def test_cli_refuses(argv, message):
    r = subprocess.run([sys.executable, "-m", "ems", "optimize", "--duty", DUTY, *argv], capture_output=True,
                       text=True)
    assert r.returncode == 2, r.stderr
    assert message in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_cli_cost_optimum_reports_the_fuel_optimum_beside_it():
    """``ems optimize --objective cost --json``: the cost keys of the replay, the objective's prices, the proxy's
    scale from the fuel optimum's replay and that optimum's figures; the fuel objective's keys are all there."""
    import json
    r = subprocess.run([sys.executable, "-m", "ems", "optimize", "--duty", DUTY, "--method", "dp", "--objective", "cost",
                        "--soc-points", "601", "--no-grid-tolerance", "--json"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    for key in ("fuel_kg", "fuel_soc_corrected_kg", "solve_s", "replay_fuel_kg", "replay_error_pct", "grid"):
        assert key in d
    assert d["objective"] == "cost" and d["wear_weight"] == 1.0 and 0.0 < d["wear_proxy_scale"] < 1.0
    assert d["objective_kg"] > d["fuel_kg"]
    f = d["fuel_optimum"]
    assert d["cost_saving_per_shift_eur"] == pytest.approx(f["cost_per_shift_eur"] - d["cost_per_shift_eur"], abs=1e-12)
    assert d["battery_cycle_wear_share"] > 0.0 and d["battery_life_years"] > 0.0


# ---- depot charging after the shift (ems.optimal.objective.DepotTerminal, ems.depot.grid_curve) ----------
def test_grid_curve_is_the_depot_charge_from_every_soc(case):
    """One charge from the window's bottom gives the grid energy from every SOC: the same as a charge started
    there (``ems.depot.depot_charge``), to within one 1-s step's energy (150 kW x 1 s / 0.95 = 44 Wh; the charges
    start between two of the curve's samples)."""
    from ems.depot import depot_charge, grid_curve
    v, e, _ = case
    curve = grid_curve(v.battery, e.charger_W, e.charger_efficiency)
    for soc in (v.battery.soc_min, 0.37, 0.6, 0.9, 0.949):
        direct = depot_charge(v.battery, soc, e.charger_W, e.charger_efficiency).grid_J
        assert float(curve.at(np.array([soc]))[0]) == pytest.approx(direct, abs=e.charger_W / e.charger_efficiency)
    assert float(curve.at(np.array([v.battery.soc_initial + 0.01]))[0]) == 0.0


def test_depot_charged_plan(case):
    """With the depot charging after the shift the DP may end below its start SOC: it burns no more fuel than
    the plan that must end at the start (its terminal set is larger), the grid energy of its end SOC is the
    depot's charge of the replay to within the replay's SOC error, and the shift's energy balance with the
    charge closes (``ems.depot.shift_balance``)."""
    import ems
    v, e, _ = case
    duty = load_duty(DUTY)
    kw = dict(method="dp", soc_points=601, grid_tolerance=False, economics=e)
    plain = ems.optimize(v, duty, **kw)
    depot = ems.optimize(v, duty, depot_charge=True, **kw)
    r = depot.to_dict()
    assert depot.fuel_kg <= plain.fuel_kg * (1.0 + GRID_REL)
    assert depot.plan.soc[-1] <= v.battery.soc_initial + 1.0 / 600.0        # at most a grid step above
    assert r["depot_charge"] and r["fuel_soc_corrected_kg"] == pytest.approx(depot.fuel_kg, rel=1e-12)
    assert r["depot_grid_kWh"] == pytest.approx(r["plan_depot_grid_kWh"], rel=0.05)   # 5 %: the replay's SOC
    assert r["shift_energy_balance_rel"] < 1e-9
    assert r["electricity_cost_eur"] == pytest.approx(r["depot_grid_kWh"] * 0.18, rel=1e-9)   # 0.18 EUR/kWh


def test_cli_depot_refuses_a_terminal_soc():
    r = subprocess.run([sys.executable, "-m", "ems", "optimize", "--duty", DUTY, "--depot-charge", "--soc-end", "0.8"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "--soc-end: with --depot-charge" in r.stderr and len(r.stderr.splitlines()) == 1

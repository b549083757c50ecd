"""The global reference (DP) against the bound, the NLP and the rules (the bound itself: ``tests/test_bound.py``)."""
import itertools

import numpy as np
import pytest

from ems.optimal.bound import run_bound
from ems.optimal.demand import Demand
from ems.optimal.dp import DpOptions, solve

DP_GRID_TOL = 0.002  # the DP's grid error: 601 -> 1201 SOC points moves its fuel by 0.1 % (ems.optimal.dp)
NLP_DP_TOL = 0.005   # the NLP at most 0.5 % above the DP (issue 17's target)


def test_bound_below_dp_below_nlp_below_rules_on_every_duty(plans, hybrid744):
    """On every duty: the NLP plan's replay burns at least the bound of its own trajectory and end SOC (no
    tolerance: a bound); on the reference trajectory at the start SOC, the NLP at most 0.5 % above the DP (it
    may be below by the DP's grid error: its sequence is the DP's, its powers continuous and its SOC exact,
    ``tests/test_nlp.py`` checks both sides at the DP's tolerance), NLP <= each rule."""
    for name, (plan, replay, _, rules) in plans.items():
        demand = plan.demand
        assert run_bound(replay).lower_bound_kg <= replay.summary()["fuel_kg"], name
        d = solve(hybrid744, demand, DpOptions(grid_tolerance=False)).fuel_soc_corrected_kg
        assert plan.fuel_kg <= d * (1 + NLP_DP_TOL), (name, d, plan.fuel_kg)
        for rule, s in rules.items():
            assert plan.fuel_kg <= s["fuel_kg"] * (1 + DP_GRID_TOL), (name, rule)


def test_dp_matches_enumeration_on_a_tiny_case(hybrid744):
    """Six one-minute intervals, the engine off or at 100, 200 or 300 kW, a loss-free battery with a flat
    open-circuit voltage and no engine-cooling aux: every transition moves the SOC by a whole number of
    100 kW-minutes, and the capacity is chosen so that this is exactly one grid step (0.009). Then the DP's
    linear interpolation is exact, and its optimum equals the cheapest of all 4^6 control sequences that end
    within one step of the start (to float rounding)."""
    from ems.optimal import dp as dp_mod
    from sim import xp_numpy
    from sim.backend import on
    from sim.components import battery as bat_eq
    step_j = 100e3 * 60.0
    bat = hybrid744.battery._replace(cell_resistance_ohm=1e-15, ocv_cell_V=np.full(9, 2.3),
                                     capacity_J=step_j / 0.009, soc_initial=0.1 + 0.009 * 94)
    veh = hybrid744._replace(battery=bat, aux=hybrid744.aux._replace(eng_fan_min_W=0.0, eng_fan_max_W=0.0))
    n, dt = 6, 60.0
    d = np.array([300e3, -200e3, 0.0, 400e3, 100e3, 0.0])
    demand = Demand(dt_s=dt, t_s=np.arange(n) * dt, p_trac_W=d, p_aux_base_W=np.zeros(n),
                    p_trac_max_W=np.maximum(d, 0), v_mps=np.ones(n), duration_s=n * dt, reference={})
    opts = DpOptions(soc_points=101, levels_W=(100e3, 200e3, 300e3), start_cost_kg=0.0, grid_tolerance=False)
    plan = solve(veh, demand, opts)
    p_c, fuel_c, fan_c = dp_mod._controls(veh, 0, opts.levels_W)
    current, soc_after = on(bat_eq.current_A, xp_numpy), on(bat_eq.soc_after, xp_numpy)
    limits = on(bat_eq.power_limits_W, xp_numpy)
    best = np.inf
    for seq in itertools.product(range(len(p_c)), repeat=n):
        soc, fuel, ok = bat.soc_initial, 0.0, True
        for k, c in enumerate(seq):
            pdis, pch = limits(soc, dt, bat)
            pb = max(d[k] + fan_c[c] - p_c[c], -pch)
            if pb > pdis + 1e-6:
                ok = False
                break
            soc = float(soc_after(soc, current(pb, soc, bat), dt, bat))
            fuel += fuel_c[c] * dt
        if ok and abs(soc - bat.soc_initial) <= 0.009 * (1 + 1e-6):
            best = min(best, fuel)
    assert np.isfinite(best)
    assert plan.fuel_kg == pytest.approx(best, rel=1e-9)


def test_dp_grid_tolerance_shrinks_with_refinement(dp_duty6):
    """Duty 6: the figure's change when the SOC step is halved falls as the grid is refined, 301 -> 601 ->
    1201 points; the default refinement stops once that change is within ``tolerance_rel`` (0.3 %) of the
    figure, returns the finest grid's plan and reports the last change as its tolerance. The grids are
    nested, so the default's 1201-point plan is the ladder's (same solve, to round-off)."""
    ladder, default = dp_duty6
    (n0, f0), (n1, f1), (n2, f2) = ladder.grid["refinements"]
    assert (n0, n1, n2) == (301, 601, 1201) and ladder.grid["plan_soc_points"] == 1201
    assert abs(f2 - f1) < abs(f1 - f0)
    assert ladder.fuel_soc_corrected_kg == pytest.approx(f2, rel=1e-12)
    steps = default.grid["refinements"]
    assert steps[0][0] == 601 and default.grid["plan_soc_points"] == steps[-1][0]
    assert default.grid_tolerance_kg == pytest.approx(abs(steps[-1][1] - steps[-2][1]), rel=1e-12)
    assert default.grid_tolerance_kg <= 0.003 * default.fuel_soc_corrected_kg or steps[-1][0] == 2401
    if steps[-1][0] == 1201:
        assert default.fuel_soc_corrected_kg == pytest.approx(f2, rel=1e-9)


def test_cli_dp_and_bound_json(tmp_path, capsys):
    """``ems optimize --method dp|bound --json`` keys; the DP's plan is replayed in the simulator."""
    import json

    from ems.cli import main
    from tests.conftest import CASES
    from tests.test_nlp import SHORT
    path = tmp_path / "short.toml"
    path.write_text(SHORT)
    vehicle = str(CASES / "vehicles" / "hybrid744.toml")
    assert main(["optimize", "--method", "dp", "--vehicle", vehicle, "--duty", str(path), "--json"]) == 0
    dp = json.loads(capsys.readouterr().out)
    for key in ("fuel_kg", "replay_fuel_kg", "solve_s", "grid", "grid_tolerance_kg", "start_cost_kg"):
        assert key in dp
    assert dp["replay_completed"] and dp["grid_tolerance_kg"] >= 0.0
    assert main(["optimize", "--method", "bound", "--vehicle", vehicle, "--duty", str(path), "--json"]) == 0
    b = json.loads(capsys.readouterr().out)
    for key in ("lower_bound_kg", "status", "solve_s"):
        assert key in b
    # the DP's model (1-s means, the operating line) sits above the bound of its trajectory on every shipped
    # duty (2-8 %), which no proof says it must: a sanity check with the DP's grid error as its tolerance
    assert b["lower_bound_kg"] <= dp["fuel_soc_corrected_kg"] * 1.002
    assert b["certified"] is False and b["not_proved"]

"""Battery wear (``sim.components.wear``) and what a run costs (``ems.economics``), checked by hand: rainflow
cycles of synthetic SOC traces, equivalent full cycles of a known throughput, calendar ageing over a year, the
convex proxy against the rainflow figure, the economics file, a shift's cost and the rebuild's payback. No
simulation runs here (the costs of real runs are checked in ``tests/test_compare.py``)."""
import math

import numpy as np
import pytest
import rainflow

from ems import economics as eco
from sim import xp_numpy
from sim.backend import on
from sim.cases.economics import load_economics
from sim.cases.params import BatteryAgeingParams
from sim.components import wear
from sim.units import J_PER_KWH, S_PER_H, S_PER_YEAR
from tests.conftest import CASES

# the shipped cell's figures (cases/vehicles/hybrid744.toml, [battery.ageing]), written out so that the hand
# calculations below read them
N_REF, K, C_REF, SLOPE, L_CAL = 20000.0, 1.2, 1.0, 0.16, 15.0
AGEING = BatteryAgeingParams(cycles_to_eol=N_REF, dod_exponent=K, c_rate_ref_per_h=C_REF, c_rate_slope_h=SLOPE,
                             calendar_life_s=L_CAL * S_PER_YEAR, end_of_life_capacity=0.8)


def trace(points, hours_per_leg=1.0, per_leg=100):
    """A SOC trace through ``points`` at a constant rate on each leg: (t [s], soc)."""
    t = np.arange(len(points)) * hours_per_leg * S_PER_H
    tt = np.linspace(0.0, t[-1], (len(points) - 1) * per_leg + 1)
    return tt, np.interp(tt, t, points)


def test_the_shipped_vehicle_carries_these_ageing_figures(hybrid744, loco744):
    assert hybrid744.battery_ageing == AGEING
    assert loco744.battery_ageing is None      # no battery, no ageing table


def test_rainflow_counts_a_known_trace_as_by_hand():
    """0.9 0.5 0.8 0.6 0.9 0.3 0.9 (ASTM E1049-85, 5.4.4): the inner 0.8-0.6 is a full cycle of 0.2; the rest
    is residual half cycles, 0.9-0.5 and 0.5-0.9 of 0.4, 0.9-0.3 and 0.3-0.9 of 0.6."""
    t, soc = trace([0.9, 0.5, 0.8, 0.6, 0.9, 0.3, 0.9])
    c = wear.rainflow_cycles(soc)
    got = sorted(zip(np.round(c.depth, 12), c.count, strict=True))
    assert got == [(0.2, 1.0), (0.4, 0.5), (0.4, 0.5), (0.6, 0.5), (0.6, 0.5)]
    assert t[c.start[0]] == 2 * S_PER_H and t[c.end[0]] == 3 * S_PER_H   # the full cycle from the 0.8 to the 0.6
    # at 0.4 C or less (below the reference 1 C): wear sum of count x d^k / N_ref
    by_hand = (0.2 ** K + 0.5 * 0.4 ** K * 2 + 0.5 * 0.6 ** K * 2) / N_REF
    w = wear.cycle_wear(t, soc, AGEING)
    assert w.wear_share == pytest.approx(by_hand, rel=1e-12)
    assert w.equivalent_full_cycles == pytest.approx((0.4 + 0.3 + 0.2 + 0.3 + 0.6 + 0.6) / 2, rel=1e-12)
    assert w.max_depth == pytest.approx(0.6) and w.cycles == 3.0


def test_the_c_rate_factor_of_a_fast_cycle():
    """One cycle 0.9 -> 0.1 -> 0.9 at 5 C (0.16 h a leg): 1 + 0.16 x (5 - 1) = 1.64 times the wear of a slow one,
    two half cycles of depth 0.8."""
    t, soc = trace([0.9, 0.1, 0.9], hours_per_leg=0.8 / 5.0)
    w = wear.cycle_wear(t, soc, AGEING)
    assert w.wear_share == pytest.approx(1.64 * 0.8 ** K / N_REF, rel=1e-9)
    slow = wear.cycle_wear(*trace([0.9, 0.1, 0.9], hours_per_leg=1.0), AGEING)
    assert slow.wear_share == pytest.approx(0.8 ** K / N_REF, rel=1e-9)  # 0.8 C: below the reference rate


def test_the_thinned_count_is_the_packages_count_of_the_whole_trace():
    """``rainflow_cycles`` gives the package only the reversals; on random walks with flat stretches (a SOC
    that holds while the battery rests) the cycles are those of the whole trace, index for index."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        steps = rng.choice([-1.0, 0.0, 1.0], size=400, p=[0.4, 0.2, 0.4]) * rng.uniform(0, 0.01, 400)
        x = np.round(0.5 + np.cumsum(steps), 6)
        mine = wear.rainflow_cycles(x)
        theirs = list(rainflow.extract_cycles(x))
        assert [(r, c, i, j) for r, _, c, i, j in theirs] == list(zip(mine.depth, mine.count, mine.start, mine.end))


def test_equivalent_full_cycles_of_a_known_throughput(hybrid744):
    """Ten cycles of 0.1 from the start SOC (0.95) move 10 x 2 x 0.1 = 2 capacities: 1 equivalent full cycle and
    twice the capacity (207 kWh) in throughput; the trace ends at the start SOC, so nothing is closed."""
    cap_kWh = hybrid744.battery.capacity_J / J_PER_KWH
    t, soc = trace([0.95, 0.85] * 10 + [0.95], hours_per_leg=0.1)
    k = eco.battery_wear_keys(hybrid744, t[1:], soc[1:])
    assert k["battery_equivalent_full_cycles"] == pytest.approx(1.0, rel=1e-12)
    assert k["battery_throughput_kWh"] == pytest.approx(2.0 * cap_kWh, rel=1e-12)
    assert k["battery_rainflow_cycles"] == pytest.approx(10.0)    # nine full cycles and two halves
    # 1 C: no C-rate factor; ten cycles of 0.1
    assert k["battery_cycle_wear_share"] == pytest.approx(10 * 0.1 ** K / N_REF, rel=1e-9)


def test_a_run_ending_emptier_is_closed_by_its_recharge(hybrid744):
    """A trace 0.95 -> 0.55 is half a cycle of 0.4; closed by the recharge back to 0.95 it is a whole one."""
    t, soc = trace([0.95, 0.55])
    k = eco.battery_wear_keys(hybrid744, t[1:], soc[1:], close_s=3600.0)
    assert k["battery_cycle_wear_share"] == pytest.approx(0.4 ** K / N_REF, rel=1e-9)
    assert k["battery_equivalent_full_cycles"] == pytest.approx(0.4, rel=1e-12)
    assert eco.battery_wear_keys(hybrid744._replace(battery=hybrid744.battery._replace(present=False)),
                                 t, soc)["battery_throughput_kWh"] is None


def test_calendar_ageing_over_a_year():
    assert wear.calendar_wear_share(S_PER_YEAR, AGEING) == pytest.approx(1.0 / L_CAL, rel=1e-12)
    assert wear.life_years(0.0, 3000, AGEING) == pytest.approx(L_CAL, rel=1e-12)   # standing: the calendar life
    # 3000 runs of 2e-5 each: 0.06 of the cycle life a year plus 1/15 of the calendar life
    assert wear.life_years(2e-5, 3000, AGEING) == pytest.approx(1.0 / (0.06 + 1.0 / 15.0), rel=1e-12)


def test_the_proxy_is_convex_and_matches_a_full_cycle():
    """At 3 C a full cycle (depth 1, 2/3 h) wears 1 + 0.16 x 2 = 1.32 / N_ref by rainflow; the proxy integrated
    over it gives the same within its smoothing (0.001 C: 1e-3 relative). Its second differences are >= 0
    (convex) and it is 0 at rest."""
    proxy = on(wear.wear_rate_proxy_per_s, xp_numpy)
    S = wear.SMOOTH_PER_H
    cap = 100.0 * J_PER_KWH
    p3 = 3.0 * cap / S_PER_H                     # 3 C in W
    assert float(proxy(p3, cap, AGEING, S)) * (2.0 / 3.0 * S_PER_H) == pytest.approx(1.32 / N_REF, rel=1e-3)
    assert float(proxy(-p3, cap, AGEING, S)) == float(proxy(p3, cap, AGEING, S))
    assert float(proxy(0.0, cap, AGEING, S)) == 0.0
    p = np.linspace(-6.0, 6.0, 2401) * cap / S_PER_H
    w = proxy(p, cap, AGEING, S)
    assert np.all(np.diff(w, 2) >= -1e-18)       # rounding of values near 1e-8
    assert float(wear.wear_rate_proxy_per_s(p3, cap, AGEING, S)) == pytest.approx(float(proxy(p3, cap, AGEING, S)))


# ---- the economics file and a shift's costs ----------------------------------------------------------
ROUND = """name = "round"
[prices]
fuel_EUR_per_l = 1.0
electricity_EUR_per_kWh = 0.2
co2_EUR_per_t = 100
[capital]
battery_EUR_per_kWh = 1000
engine_EUR_per_kW = 200
generator_EUR_per_kW = 100
removed_parts_credit = 1.0
[maintenance]
engine_EUR_per_h_per_kW = 0.01
[emissions]
fuel_kg_co2_per_l = 3.0
grid_kg_co2_per_kWh = 0.5
[operation]
shifts_per_year = 1000
[finance]
discount_rate = 0.1
service_life_years = 20
"""


@pytest.fixture
def econ(tmp_path):
    p = tmp_path / "round.toml"
    p.write_text(ROUND)
    return load_economics(p)


def test_the_shipped_economics_file_loads():
    e = load_economics(CASES / "economics" / "cz_2024.toml")
    assert e.fuel_EUR_per_m3 == 1200.0 and e.shifts_per_year == 3000
    assert (e.charger_W, e.charger_efficiency) == (150e3, 0.95)


def test_a_shift_costs_what_the_hand_says(hybrid744, econ):
    """10 kg of fuel at 0.835 kg/l is 11.976 l: 11.98 EUR, 35.93 kg CO2 (3.59 EUR); 1 h of the 403 kW engine at
    0.01 EUR/(h kW) is 4.03 EUR; 2 kWh from the grid 0.40 EUR and 1 kg CO2 (0.10 EUR); the battery (206.9 kWh,
    206 945 EUR) uses 1e-5 of its cycle life and 1 / (15 x 1000) of its calendar life: 16.69 EUR."""
    use = eco.RunUse(fuel_kg=10.0, engine_s=3600.0, grid_J=2.0 * J_PER_KWH, cycle_wear_share=1e-5)
    c = eco.shift_costs(use, hybrid744, econ)
    litres = 10.0 / 0.835
    battery = hybrid744.battery.capacity_J / J_PER_KWH * 1000.0
    share = 1e-5 + 1.0 / (L_CAL * 1000)
    assert c["fuel_cost_eur"] == pytest.approx(litres * 1.0, rel=1e-12)
    assert c["maintenance_cost_eur"] == pytest.approx(0.01 * 403.0, rel=1e-12)
    assert c["electricity_cost_eur"] == pytest.approx(0.4, rel=1e-12) and c["electricity_kWh"] == pytest.approx(2.0)
    assert c["co2_kg"] == pytest.approx(3.0 * litres + 0.5 * 2.0, rel=1e-12)
    assert c["co2_cost_eur"] == pytest.approx(0.1 * (3.0 * litres + 1.0), rel=1e-12)
    assert c["battery_wear_share"] == pytest.approx(share, rel=1e-12)
    assert c["battery_wear_cost_eur"] == pytest.approx(share * battery, rel=1e-12)
    assert c["battery_life_years"] == pytest.approx(1.0 / (1000 * 1e-5 + 1.0 / L_CAL), rel=1e-12)
    total = litres + 4.03 + 0.4 + 0.1 * (3.0 * litres + 1.0) + share * battery
    assert c["cost_per_shift_eur"] == pytest.approx(total, rel=1e-12)
    assert c["cost_per_year_eur"] == pytest.approx(1000 * total, rel=1e-12)
    assert c["co2_per_year_kg"] == pytest.approx(1000 * (3.0 * litres + 1.0), rel=1e-12)


def test_without_a_battery_there_is_no_battery_cost(loco744, econ):
    c = eco.shift_costs(eco.RunUse(fuel_kg=20.0, engine_s=7200.0), loco744, econ)
    assert c["battery_wear_cost_eur"] == 0.0 and c["battery_life_years"] is None
    assert c["cost_per_shift_eur"] == pytest.approx(20 / 0.835 * 1.3 + 2 * 0.01 * 970, rel=1e-12)


def test_the_rebuilds_capital_by_hand(hybrid744, loco744, econ):
    """Battery 206.9 kWh x 1000, engine 403 kW x 200, PMSG 400.2 kW x 100, less the 744's 970 kW x 200 and its
    alternator (555 V x 1060 A x sqrt 3 x 0.9 = 917.1 kW) x 100."""
    gen_h = 400 * 722 * math.sqrt(3) * 0.8
    gen_d = 555 * 1060 * math.sqrt(3) * 0.9
    assert eco.generator_rated_W(hybrid744.generator) == pytest.approx(gen_h, rel=1e-9)
    assert eco.generator_rated_W(loco744.generator) == pytest.approx(gen_d, rel=1e-9)
    battery = hybrid744.battery.capacity_J / J_PER_KWH * 1000.0
    by_hand = battery + 403e3 * 0.2 + gen_h * 0.1 - 970e3 * 0.2 - gen_d * 0.1
    assert eco.rebuild_capital_eur(hybrid744, loco744, econ) == pytest.approx(by_hand, rel=1e-9)
    nothing_back = econ._replace(removed_parts_credit=0.0, other_EUR=5e4)
    assert eco.rebuild_capital_eur(hybrid744, loco744, nothing_back) == pytest.approx(
        battery + 403e3 * 0.2 + gen_h * 0.1 + 5e4, rel=1e-9)


def test_payback_by_hand():
    """Capital 100, saving 30 a year: simple 100 / 30 = 3.33 years; at 10 %: 27.27 + 24.79 + 22.54 = 74.60 after
    three years, 20.49 in the fourth (95.09), 18.63 in the fifth: 4 + 4.91 / 18.63 = 4.26 years."""
    flows = eco.cash_flows(100.0, 30.0, 0.0, None, 20)
    assert len(flows) == 21 and flows[0] == -100.0
    assert eco.payback_years(flows) == pytest.approx(100.0 / 30.0, rel=1e-12)
    disc = [30.0 / 1.1 ** y for y in range(1, 6)]
    assert eco.payback_years(flows, 0.1) == pytest.approx(4 + (100.0 - sum(disc[:4])) / disc[4], rel=1e-12)
    assert eco.npv_eur(flows, 0.1) == pytest.approx(-100.0 + 30.0 * (1 - 1.1 ** -20) / 0.1, rel=1e-12)
    # a battery of 50 worn out every 2 years, saving 60: -100, then +60, +10 (a new battery), +60 ...: repaid
    # half-way through year 3; over 6 years the batteries at 2 and 4 are bought, the one at 6 is not
    flows = eco.cash_flows(100.0, 60.0, 50.0, 2.0, 6)
    assert flows.tolist() == [-100.0, 60.0, 10.0, 60.0, 10.0, 60.0, 60.0]
    assert eco.payback_years(flows) == pytest.approx(2.5, rel=1e-12)
    assert eco.payback_years(eco.cash_flows(100.0, 30.0, 50.0, 2.0, 6)) is None   # never within the life


def test_against_the_diesel_by_hand(hybrid744, loco744, econ):
    """The saving is the difference of the costs per year; the cash flow adds back the battery's wear, which
    the cash flows pay as new batteries instead."""
    hyb = eco.shift_costs(eco.RunUse(fuel_kg=10.0, engine_s=1800.0, cycle_wear_share=2e-5), hybrid744, econ)
    dsl = eco.shift_costs(eco.RunUse(fuel_kg=25.0, engine_s=6000.0), loco744, econ)
    a = eco.against_baseline(hyb, dsl, hybrid744, loco744, econ)
    assert a["saving_per_year_eur"] == pytest.approx(dsl["cost_per_year_eur"] - hyb["cost_per_year_eur"], rel=1e-12)
    before = a["saving_per_year_eur"] + 1000 * hyb["battery_wear_cost_eur"]
    assert a["saving_before_wear_per_year_eur"] == pytest.approx(before, rel=1e-12)
    flows = eco.cash_flows(a["capital_cost_eur"], before, eco.battery_price_eur(hybrid744, econ),
                           hyb["battery_life_years"], 20)
    assert a["discounted_payback_years"] == eco.payback_years(flows, 0.1)
    assert a["simple_payback_years"] <= a["discounted_payback_years"]

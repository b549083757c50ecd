"""The paper's rule strategies at their thresholds (section V.B), and the best charging point."""
import numpy as np
import pytest

from ems.registry import make_controller
from sim.cases.duties import load_duty
from sim.components.genset import best_charging_power_W, charging_points
from sim.simulator import simulate
from tests.conftest import CASES


@pytest.fixture(scope="module")
def duty5():
    return load_duty(CASES / "duties" / "duty5.toml")


def _with_soc0(vehicle, soc0):
    return vehicle._replace(battery=vehicle.battery._replace(soc_initial=soc0))


def _switches(series):
    """Indices of the logged steps where the engine turned on and off."""
    on = series["engine_on"]
    d = np.diff(on)
    return np.flatnonzero(d > 0) + 1, np.flatnonzero(d < 0) + 1


def test_battery_preferred_starts_below_50_and_stops_at_95(hybrid744, duty5):
    """Starting at 52 % SOC the battery alone runs the duty until SOC falls below 50 %: the engine starts
    in the step after SOC first reads below 50 % and stops once SOC is back at 95 % (the charge cap lands
    SOC on 95 % within one step's rounding, hence 1e-3). The thresholds alone: without the cool-down after
    a charge (``cooldown_s`` = 0; the cool-down is ``tests/test_cooldown.py``'s)."""
    r = simulate(_with_soc0(hybrid744, 0.52), duty5, make_controller("battery-preferred", hybrid744, cooldown_s=0.0))
    s = r.series
    soc = s["soc"]
    ons, offs = _switches(s)
    assert len(ons) >= 1 and len(offs) >= 1
    first_low = int(np.argmax(soc < 0.50))
    assert s["engine_on"][:first_low + 1].max() == 0.0          # off while SOC >= 50 %
    assert ons[0] == first_low + 1                               # on in the next step
    for k in offs:
        assert soc[k - 1] == pytest.approx(0.95, abs=1e-3)       # off only at 95 %
    assert soc.max() <= 0.95 + 1e-3                              # charging stops at 95 %
    summ = r.summary()
    assert summ["completed"] and summ["soc_end"] == pytest.approx(0.95, abs=1e-3)
    assert summ["engine_starts"] == len(ons)


def test_battery_preferred_engine_charges_at_the_best_point(hybrid744, duty5):
    """While the train stands and the engine charges, the generator set is asked for the best point
    (least fuel per DC kWh), unless the charge cap near 95 % asks for less."""
    c = make_controller("battery-preferred", hybrid744)
    r = simulate(hybrid744, duty5, c)
    s = r.series
    charging = (s["engine_on"] == 1) & (s["v_mps"] == 0) & (s["soc"] < 0.94)
    assert charging.sum() > 100
    assert np.allclose(s["P_gen_req_W"][charging], c.p_charge_W, rtol=1e-9)


def test_diesel_preferred_ends_at_95_and_never_charges_above(hybrid744, duty5):
    """Paper: charging stops at 95 %; before the run ends the battery is recharged to 95 % (+/- 0.5 %)."""
    r = simulate(_with_soc0(hybrid744, 0.80), duty5, make_controller("diesel-preferred", hybrid744))
    summ = r.summary()
    assert summ["completed"]
    assert summ["soc_end"] == pytest.approx(0.95, abs=0.005)
    assert r.series["soc"].max() <= 0.95 + 1e-3
    assert summ["after_duty_s"] > 0  # the final charging is part of the run (fuel and duration)


def test_diesel_preferred_follows_the_demand_and_the_battery_covers_the_ramp(hybrid744, duty5):
    """Moving and not braking, the generator set is asked for the bus demand (up to its maximum); while
    its power ramp lags the battery discharges (Fig. 27); at standstill below 95 % it charges at the best
    point."""
    c = make_controller("diesel-preferred", hybrid744)
    r = simulate(_with_soc0(hybrid744, 0.85), duty5, c)
    s = r.series
    traction = (s["mode"] == 1) & (s["P_trac_dc_req_W"] > 0)
    need = s["P_trac_dc_req_W"] + s["P_aux_req_W"]
    assert np.allclose(s["P_gen_req_W"][traction], np.minimum(need[traction], c.p_max_W), rtol=1e-6, atol=1.0)
    lag = traction & (s["P_gen_dc_W"] < s["P_gen_req_W"] - 10e3)
    assert lag.sum() > 10 and np.all(s["P_batt_W"][lag] > 0)
    standing = (s["mode"] == 0) & (np.roll(s["mode"], 1) == 0)  # standing already when the step began
    charging = standing & (s["soc"] < 0.94) & (s["engine_on"] == 1) & (s["t_s"] < r.summary()["duration_s"])
    assert charging.sum() > 10
    assert np.allclose(s["P_gen_req_W"][charging], c.p_charge_W, rtol=1e-9)


def test_diesel_preferred_stops_the_engine_after_15_minutes_standing(hybrid744, tmp_path):
    """The diesel's start-stop rule: a 20-minute dwell with a full battery stops the engine 900 s after the
    arrival; it restarts for the next movement (one start)."""
    p = tmp_path / "dwell.toml"
    p.write_text('name = "dwell"\n[track]\ngrade = [[0.0, 0.0]]\nspeed_limit = [[0.0, 30.0]]\n[start]\n'
                 'dwell_s = 10\n[[move]]\nto_m = 400.0\ndwell_s = 1200\n[[move]]\nto_m = 0.0\ndwell_s = 10\n')
    r = simulate(hybrid744, load_duty(p), make_controller("diesel-preferred", hybrid744))
    s = r.series
    t, on = s["t_s"], s["engine_on"]
    t_arr = r.arrivals[0]
    assert on[(t > t_arr + 10) & (t < t_arr + 899)].min() == 1.0
    assert on[(t > t_arr + 901) & (t < t_arr + 1199)].max() == 0.0
    assert on[(t > t_arr + 1201) & (t < r.arrivals[1])].min() == 1.0
    assert r.summary()["engine_starts"] == 1


def test_minimum_on_time_is_respected(hybrid744, duty5):
    """With a 30-minute minimum on-time no engine run of the battery-preferred rule is shorter (the last
    one may be cut by the end of the run)."""
    c = make_controller("battery-preferred", hybrid744, min_on_s=1800.0)
    r = simulate(_with_soc0(hybrid744, 0.52), duty5, c)
    s = r.series
    ons, offs = _switches(s)
    for a, b in zip(ons, offs):
        assert s["t_s"][b] - s["t_s"][a] >= 1800.0 - 0.2


def test_best_point_is_near_the_map_minimum(hybrid744):
    """Hand check: the least fuel per DC kWh is the map's least BSFC divided by the generator and
    rectifier efficiencies at that point; the best point's specific consumption is at most 4 % above
    min(BSFC) / (0.95 * 0.98) (0.95: the generator's rated efficiency; the best point sits where the
    operating line meets low BSFC, not necessarily at the map's single minimum)."""
    eng, gen = hybrid744.engine, hybrid744.generator
    p = best_charging_power_W(eng, gen)
    pts = charging_points(eng, gen)
    k = int(np.argmin(np.abs(pts.p_dc_W - p)))
    sfc = pts.fuel_kgps[k] / p * 3.6e9  # g/kWh DC
    w, m = np.meshgrid(eng.fuel_speed_radps, eng.fuel_torque_Nm, indexing="ij")
    power = w * m
    ok = power > 0.3 * eng.rated_power_W
    bsfc_min = np.min(eng.fuel_rate_kgps[ok] / power[ok]) * 3.6e9
    assert bsfc_min / (0.95 * 0.98) * 0.98 < sfc < bsfc_min / (0.95 * 0.98) * 1.04
    assert 0.3 * eng.rated_power_W < p <= pts.p_dc_W[-1]


def test_hybrid_rules_refuse_a_vehicle_without_battery(loco744):
    with pytest.raises(ValueError, match="needs a battery"):
        make_controller("diesel-preferred", loco744)

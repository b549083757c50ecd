"""Duties the train cannot do end with ``completed: false`` and say where and why; a non-finite value is
caught in the step it appears and named by its block; the same inputs give the same bits."""
import math

import numpy as np
import pytest

from ems.registry import make_controller
from ems.rules.conventional import Conventional
from ems.rules.hybrid import BatteryPreferred
from sim.cases.duties import load_duty
from sim.channels import INDEX
from sim.simulator import simulate
from sim.state import S_STATUS, STALLED
from tests.conftest import CASES, one_string, write_duty


def _assert_clean_end(result):
    """Not completed, finite numbers everywhere, the energy balance still closed (to the 1e-9 of the
    shipped duties: ending early must not leave a step half-booked)."""
    s = result.summary()
    assert not s["completed"]
    data = result.data
    if not result.vehicle.battery.present:  # a vehicle without a battery logs its SOC and voltage as NaN
        data = np.delete(data, [INDEX["soc"], INDEX["U_batt_V"]], axis=1)
    assert np.all(np.isfinite(data))
    assert s["energy_balance_rel"] < 1e-9
    return s


def test_too_heavy_for_the_grade_names_the_forces(loco744, tmp_path):
    """3000 t on 25 per mille: grade force 3074 t * 9.81 * 25 / 1000 = 754 kN, three times the adhesion limit
    of the 74 t locomotive (about 240 kN): it stalls at the start and says so with the numbers."""
    d = write_duty(tmp_path, """
[track]
grade = [[0.0, 25.0]]
speed_limit = [[0.0, 30.0]]
[start]
dwell_s = 10
[[move]]
to_m = 2000.0
hauled_t = 3000
wagons = 40
wagon_type = "T4"
dwell_s = 10
""")
    r = simulate(loco744, d, Conventional())
    s = _assert_clean_end(r)
    assert r.state[S_STATUS] == STALLED
    assert "stalled in move 0 at 0.0 m" in s["status"] and "too heavy for the grade" in s["status"]
    assert "754 kN" in s["status"]  # the hand calculation above, to the kN printed


def test_an_empty_battery_with_the_engine_never_started_says_so(hybrid744):
    """Battery-preferred with ``soc_start=0`` never starts the engine in the duty (a battery-only run); with
    1 of the 12 strings (17 kWh usable) duty 8 empties the battery on the way: it stalls where the battery
    is at its minimum SOC and the message says that the sources cannot feed the traction."""
    bat = hybrid744.battery
    small = one_string(hybrid744)
    r = simulate(small, load_duty(CASES / "duties" / "duty8.toml"), make_controller("battery-preferred", small, soc_start=0.0))
    s = _assert_clean_end(r)
    assert "the sources cannot feed the traction" in s["status"] and "the engine is off" in s["status"]
    assert s["soc_end"] == pytest.approx(bat.soc_min, abs=0.002)  # derated to nothing at the window's end
    assert s["engine_starts"] == 0


def test_a_closed_track_between_stops_stalls_in_bounded_time(loco744, tmp_path):
    """A speed limit of 0 km/h between 300 and 400 m: the train control brakes to a stand before it and
    cannot go on. The ideal schedule marks the stop unreachable (no endless loop), and the run stalls
    after STALL_S of standing, short of the closed stretch, saying why."""
    d = write_duty(tmp_path, """
[track]
grade = [[0.0, 0.0]]
speed_limit = [[0.0, 20.0], [300.0, 0.0], [400.0, 20.0]]
[start]
dwell_s = 10
[[move]]
to_m = 600.0
dwell_s = 10
""")
    r = simulate(loco744, d, Conventional())
    s = _assert_clean_end(r)
    assert math.isinf(r.ideal_arrivals[0])
    assert "the speed limit there is 0 km/h" in s["status"]
    assert s["distance_m"] <= 300.0
    assert s["duration_s"] < 3600.0  # stand-still detection after 600 s, not the 4-hour time limit


def test_a_non_finite_value_is_caught_and_named(hybrid744, tmp_path):
    """A NaN cell resistance (past the loader, which would refuse it) makes the battery's current NaN at
    the first step that draws from it: the guard stops the run there and names the battery."""
    bad = hybrid744._replace(battery=hybrid744.battery._replace(cell_resistance_ohm=math.nan))
    r = simulate(bad, load_duty(CASES / "duties" / "duty5.toml"), BatteryPreferred.for_vehicle(bad))
    s = r.summary()
    assert not s["completed"]
    assert s["status"].startswith("non-finite value in block battery (channel ")
    assert r.steps < 20  # caught in the first steps, not after a run full of NaN


def test_a_non_finite_energy_account_is_caught_too(hybrid744):
    """A NaN heating value touches no logged channel, only the fuel energy account: still caught."""
    bad = hybrid744._replace(engine=hybrid744.engine._replace(fuel_lhv_Jpkg=math.nan))
    r = simulate(bad, load_duty(CASES / "duties" / "duty5.toml"), make_controller("diesel-preferred", bad))
    s = r.summary()
    assert s["status"].startswith("non-finite value in block energy accounting (account ")
    assert r.steps < 20


@pytest.mark.parametrize("strategy", ["diesel-preferred", "battery-preferred"])
def test_the_same_inputs_give_the_same_bits(hybrid744, strategy):
    duty = load_duty(CASES / "duties" / "duty7.toml")
    a = simulate(hybrid744, duty, make_controller(strategy, hybrid744))
    b = simulate(hybrid744, duty, make_controller(strategy, hybrid744))
    assert np.array_equal(a.data, b.data, equal_nan=True) and np.array_equal(a.energy, b.energy)

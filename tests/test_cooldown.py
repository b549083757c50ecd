"""One cool-down for every engine (``ems.rules.cooldown``): after the duty's end and after a charge, a running
engine idles unloaded ``cooldown_s`` before it stops, in each of the three rules alike."""
import numpy as np
import pytest

from ems.registry import make_controller
from ems.rules.cooldown import COOLDOWN_S
from sim.simulator import simulate
from tests.conftest import write_duty

DUTY = """[track]
grade = [[0.0, 0.0]]
speed_limit = [[0.0, 30.0]]
[start]
dwell_s = 30
[[move]]
to_m = 1500.0
hauled_t = 600
wagons = 12
dwell_s = 60
[[move]]
to_m = 0.0
hauled_t = 0
wagons = 0
dwell_s = 60
"""
STEP_S = 0.1   # the plant step: a state change shows within one step of its time


@pytest.fixture(scope="module")
def duty(tmp_path_factory):
    return write_duty(tmp_path_factory.mktemp("cooldown"), DUTY, "cool")


def _after_duty(result):
    s = result.series
    end = result.summary()["duration_s"]
    return s["t_s"] > end + 1e-9, s


@pytest.mark.parametrize("name,vehicle", [("conventional", "loco744"), ("diesel-preferred", "hybrid744"),
                                          ("battery-preferred", "hybrid744")])
def test_every_rule_idles_its_cool_down_after_its_last_load(name, vehicle, duty, request):
    """With ``cooldown_s`` = 300 s each rule's engine runs 300 s after its last load of the run (the duty's
    end, or the end of the after-duty charge), then stops and the run ends; in the cool-down the generator
    set gives no more than the aux (no charge: the SOC does not rise). The end of a charge is read from the
    SOC, which still rises while the engine controller ramps the charging power down (``ramp_down_Wps``):
    that ramp, plus two plant steps, is the tolerance."""
    v = request.getfixturevalue(vehicle)
    r = simulate(v, duty, make_controller(name, v, cooldown_s=300.0))
    after, s = _after_duty(r)
    assert r.completed
    on = s["engine_on"][after] > 0.5
    t = s["t_s"][after]
    if name == "conventional":
        last_load = r.summary()["duration_s"]
    else:
        charging = after & (np.diff(s["soc"], prepend=s["soc"][0]) > 0.0)
        last_load = float(s["t_s"][charging][-1]) if np.any(charging) else r.summary()["duration_s"]
    ramp_s = 0.0 if name == "conventional" else r.controller.p_charge_W / v.engine.ramp_down_Wps
    assert t[on][-1] - last_load == pytest.approx(300.0 - ramp_s / 2, abs=ramp_s / 2 + 2 * STEP_S)
    assert not on[-1]
    cooling = after & (s["t_s"] > last_load + ramp_s + 1.0) & (s["engine_on"] > 0.5)   # after the ramp's tail
    if v.battery.present:
        assert np.all(np.diff(s["soc"][cooling]) <= 1e-12)
        # the request is the aux of the step before (its fans follow the engine's power): 1 % of it
        assert np.all(s["P_gen_dc_W"][cooling] <= 1.01 * s["P_aux_W"][cooling])


def test_the_default_is_the_papers_fifteen_minutes_and_zero_restores_stopping_when_charged(hybrid744, duty):
    """Default 900 s (the paper's 15 minutes, every engine); 0 s: the hybrid stops as soon as it is charged
    (the paper's literal ending of the hybrid runs), 900 s later and with more fuel (idle and aux)."""
    assert COOLDOWN_S == 900.0
    bp = make_controller("battery-preferred", hybrid744)
    assert bp.cooldown_s == 900.0
    default = simulate(hybrid744, duty, bp).summary()
    none = simulate(hybrid744, duty, make_controller("battery-preferred", hybrid744, cooldown_s=0.0)).summary()
    assert default["after_duty_s"] - none["after_duty_s"] == pytest.approx(900.0, abs=2 * STEP_S)
    assert default["fuel_kg"] > none["fuel_kg"]


def test_the_mpc_fallback_state_fits_the_rule_state():
    """The MPC keeps the battery-preferred rule's state inside its own set-points (``ems.mpc.setpoints``):
    the slot must be as long as the rule's state, or the compiled rule writes past the array."""
    from ems.mpc.setpoints import N_SP, SP_RULE_STATE
    from ems.rules.hybrid import BatteryPreferred
    rule = BatteryPreferred(capacity_J=1.0, p_max_W=1.0, p_charge_W=1.0)
    assert N_SP - SP_RULE_STATE == len(rule.initial_state())

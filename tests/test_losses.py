"""Hand calculations for the losses of issue 18 item 6 (engine and generator): the full-load curve capped at
the rated power, the Willans line of the fuel at low load, the wound-field alternator's no-load loss that
follows its excitation. Each is switchable to the behaviour before by a case-file choice; the tests load
the shipped files and copies with that choice changed (engine files alone: no operating line, fast)."""
import math

import pytest

from sim.cases.engines import load_engine
from sim.components import engine
from tests.conftest import CASES

RPM = math.pi / 30
RAMPS = dict(ramp_up_Wps=1e5, ramp_down_Wps=1e5)


def engine_file(tmp_path, name, old="", new=""):
    """The shipped engine file ``name`` (its map named by absolute path) with ``old`` replaced by ``new``."""
    text = (CASES / "engines" / f"{name}.toml").read_text()
    text = text.replace('file = "../maps/', f'file = "{CASES / "maps"}/')
    if old:
        assert old in text
        text = text.replace(old, new)
    p = tmp_path / f"{name}.toml"
    p.write_text(text)
    return load_engine(p, **RAMPS)[1]


@pytest.fixture(scope="module")
def e3508():
    return load_engine(CASES / "engines" / "cat_3508b.toml", **RAMPS)[1]


def test_full_load_of_the_3508_is_capped_at_its_970_kW(e3508, tmp_path):
    """The C15 map scaled to 970 kW at 1800 rpm (torques x 970 kW / (1477 N m x 1800 rpm) = x 3.4841): its
    1900-rpm row (1629 rpm scaled) gives 1687 x 3.4841 = 5877.7 N m, 1002.4 kW at 170.6 rad/s, above the rating, so eq. 2
    gives 970 kW / 170.6 rad/s = 5686 N m there; at rated speed the curve is the rating itself (970 kW); at
    the map's 650-rpm row (557 rpm) it is 406 kW and uncapped. With ``full_load = "map"`` the curve is the
    map's (the behaviour before). Tolerances: 1e-9 relative (the scale is computed, the rest rounding)."""
    scale = 970e3 / (1477.0 * 1800 * RPM)
    w = 1900 * 1800 / 2100 * RPM
    assert engine.max_torque_Nm(w, e3508) == pytest.approx(970e3 / w, rel=1e-9)
    assert 1687.0 * scale * w == pytest.approx(1002.4e3, rel=1e-4)     # the hand figure above, to its digits
    assert engine.max_torque_Nm(1800 * RPM, e3508) * 1800 * RPM == pytest.approx(970e3, rel=1e-9)
    w_low = 650 * 1800 / 2100 * RPM
    assert engine.max_torque_Nm(w_low, e3508) == pytest.approx(1996.9 * scale, rel=1e-9)
    uncapped = engine_file(tmp_path, "cat_3508b", 'full_load = "capped_at_rated_power"', 'full_load = "map"')
    assert engine.max_torque_Nm(w, uncapped) == pytest.approx(1687.0 * scale, rel=1e-9)
    assert math.isinf(uncapped.full_load_power_cap_W)

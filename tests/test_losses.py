"""Hand calculations for the losses of issue 18 item 6 (engine and generator): the full-load curve capped at
the rated power, the Willans line of the fuel at low load, the wound-field alternator's no-load loss that
follows its excitation. Each is switchable to the behaviour before by a case-file choice; the tests load
the shipped files and copies with that choice changed (engine files alone: no operating line, fast)."""
import math

import pytest

from sim.cases.engines import load_engine, read_bsfc_map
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


def _willans_by_hand(row, cols, w):
    """Least-squares line fuel = a + b P through the 3508-scaled map's cells ``row`` (C15 map row), columns
    ``cols``, at speed ``w``: (a [kg/s], b [kg/J], largest relative residual)."""
    rpm, maxtrq, torque, bsfc = read_bsfc_map(CASES / "maps" / "cat_c15_bsfc_map.csv")
    scale = 970e3 / (1477.0 * 1800 * RPM)
    p = torque[:cols] * scale * w
    f = bsfc[row, :cols] * 1e-3 / 3.6e6 * p
    pm, fm = sum(p) / cols, sum(f) / cols
    b = sum((p - pm) * (f - fm)) / sum((p - pm) ** 2)
    a = fm - b * pm
    return a, b, max(abs(a + b * p - f) / f)


def test_willans_line_of_the_3508(e3508, tmp_path):
    """The no-load fuel is the Willans line's intercept, fitted at each map speed to the columns up to half
    its full-load torque: at the C15 map's 1200-rpm row (1029 rpm scaled; full load 2102 N m, so the five
    columns 200-1000 N m) and its 650-rpm row (557 rpm; full load 1996.9 N m: four columns). The fits'
    intercepts, interpolated to 600 rpm, give 4.43 l/h against the paper's 4.5 l/h (Table I, the
    manufacturer's; -1.5 %, within its declared 5 % measurement error), so every intercept is scaled by
    4.5 / 4.43 and the idle fuel is the file's. The fitted line goes through its points within 3.2 % (the
    residual of this map's part load, itself estimated in ADVISOR). With ``low_load = "friction_scaled"``
    the column is the idle fuel times the ratio of the friction power to its value at idle (interpolated
between the map's rows, as the loader does; the behaviour before). Tolerances: 1e-9
    relative where the model computes what the hand does; 1e-3 on the quoted figures (their digits)."""
    lph = 3600.0 / 0.835
    w_lo, w_hi, w_idle = 650 * 1800 / 2100 * RPM, 1200 * 1800 / 2100 * RPM, 600 * RPM
    a_lo, _, r_lo = _willans_by_hand(0, 4, w_lo)
    a_hi, b_hi, r_hi = _willans_by_hand(1, 5, w_hi)
    fit_idle = a_lo + (a_hi - a_lo) * (w_idle - w_lo) / (w_hi - w_lo)
    assert fit_idle * lph == pytest.approx(4.43, abs=5e-3)
    anchor = 4.5 / lph / fit_idle
    assert engine.fuel_rate_kgps(w_hi, 0.0, 1.0, e3508) == pytest.approx(anchor * a_hi, rel=1e-9)
    assert engine.fuel_rate_kgps(w_idle, 0.0, 1.0, e3508) * lph == pytest.approx(4.5, rel=1e-9)
    assert max(r_lo, r_hi) < 0.032
    assert 1.0 / (b_hi * 42.7e6) == pytest.approx(0.447, abs=1e-3)     # marginal efficiency at 1029 rpm
    # linear in brake power between zero and the first column at that speed (the bilinear table's segment)
    t1 = 200.0 * 970e3 / (1477.0 * 1800 * RPM)
    mid = engine.fuel_rate_kgps(w_hi, 0.5 * t1, 1.0, e3508)
    ends = engine.fuel_rate_kgps(w_hi, 0.0, 1.0, e3508) + engine.fuel_rate_kgps(w_hi, t1, 1.0, e3508)
    assert mid == pytest.approx(0.5 * ends, rel=1e-9)
    old = engine_file(tmp_path, "cat_3508b", 'low_load = "willans"', 'low_load = "friction_scaled"')
    pf = [engine.friction_torque_Nm(w, old) * w for w in (w_lo, w_hi)]   # friction power at the two rows,
    ratio = pf[1] / (pf[0] + (pf[1] - pf[0]) * (w_idle - w_lo) / (w_hi - w_lo))   # interpolated to idle
    assert engine.fuel_rate_kgps(w_hi, 0.0, 1.0, old) * lph == pytest.approx(4.5 * ratio, rel=1e-9)

"""Hand calculations for the losses of issue 18 item 6 (engine and generator): the full-load curve capped at
the rated power, the Willans line of the fuel at low load, the wound-field alternator's no-load loss that
follows its excitation. Each is switchable to the behaviour before by a case-file choice; the tests load
the shipped files and copies with that choice changed (engine files alone: no operating line, fast)."""
import math

import pytest

from sim.cases.engines import load_engine, read_bsfc_map
from sim.components import engine, generator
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


def test_the_744_alternators_noload_loss_follows_its_excitation(loco744, tmp_path):
    """The 744's alternator (estimated plate: 555 V, 1060 A, cos phi 0.9, 95.5 %, 1800 rpm): rated output
    sqrt(3) x 555 x 1060 x 0.9 = 917.08 kW, loss 917.08 / 0.955 - 917.08 = 43.21 kW, no-load half
    P0n = 21.61 kW, split 0.2 friction and windage, 0.4 iron, 0.4 field and exciter. At idle (600 rpm,
    w = 1/3) the regulator holds the rated flux (the bus would need 3 x it), so with no load:
    friction 0.2 P0n / 3 = 1440 W, iron 0.4 P0n (1/3)^1.5 = 1663 W, field 0.4 P0n / (1 + 2 x 2 x 0.4359 + 4)
    = 1282 W: 4385 W, where eq. 29 gave P0n / 3 = 7202 W (``noload_loss = "speed_proportional"``, the
    behaviour before). At the rated point the loss is still eq. 28's 43.21 kW (efficiency 0.955). Tolerances:
    1e-9 relative where the model computes the hand formula; 1e-3 on the quoted figures (their digits)."""
    g = loco744.generator
    p_el = math.sqrt(3) * 555 * 1060 * 0.9
    p0n = 0.5 * (p_el / 0.955 - p_el)
    w_idle = 600 * RPM
    s = math.sqrt(1 - 0.81)
    by_hand = 0.2 * p0n / 3 + 0.4 * p0n * (1 / 3) ** 1.5 + 0.4 * p0n / (1 + 2 * 2.0 * s + 4.0)
    assert generator.loss_W(w_idle, 0.0, g) == pytest.approx(by_hand, rel=1e-9)
    assert by_hand == pytest.approx(4385, rel=1e-3)
    assert generator.loss_W(g.rated_speed_radps, g.rated_torque_Nm, g) == pytest.approx(2 * p0n, rel=1e-12)
    assert generator.efficiency(g.rated_speed_radps, g.rated_torque_Nm, g) == pytest.approx(0.955, rel=1e-12)
    # the field current rises with load: at half the rated torque at rated speed the field loss is
    # 0.4 P0n (1 + 2 x 2 s 0.5 + 4 x 0.25) / 6.744 and the rest as eq. 29 (friction, iron at w = 1, Joule / 4)
    half = 0.2 * p0n + 0.4 * p0n + 0.4 * p0n * (1 + 2 * 2.0 * s * 0.5 + 1.0) / (1 + 4.0 * s + 4.0) + p0n / 4
    assert generator.loss_W(g.rated_speed_radps, 0.5 * g.rated_torque_Nm, g) == pytest.approx(half, rel=1e-9)
    text = (CASES / "vehicles" / "loco744.toml").read_text().replace('file = "../engines/',
                                                                     f'file = "{CASES / "engines"}/')
    old_text = text.replace('noload_loss = "iron_and_excitation"', 'noload_loss = "speed_proportional"')
    assert old_text != text
    (tmp_path / "old744.toml").write_text(old_text)
    from sim.cases.vehicles import load_vehicle
    g_old = load_vehicle(tmp_path / "old744.toml").generator
    assert generator.loss_W(w_idle, 0.0, g_old) == pytest.approx(p0n / 3, rel=1e-9)
    assert p0n / 3 == pytest.approx(7202, rel=1e-3)


@pytest.mark.parametrize("p_el", [-5e4, 0.0, 1.6e4, 4e5, 1.2e6])
@pytest.mark.parametrize("rpm", [600, 1200, 1800])
def test_the_wound_field_inverse_map(loco744, p_el, rpm):
    """M = f(omega, P_el) inverts eq. 31 with the wound-field loss A + B |M| + C M^2 in both quadrants (closed
    form: 1e-9 relative); 1.2 MW at 600 rpm is beyond the largest output there (about 0.94 MW), which it returns."""
    g = loco744.generator
    m = generator.torque_for_power_Nm(rpm * RPM, p_el, g)
    a, b, c = generator.loss_coefficients(rpm * RPM, g)
    lin = rpm * RPM - b
    most = lin * lin / (4 * c) - a                                    # the vertex of M omega - loss, M > 0
    assert generator.electric_power_W(rpm * RPM, m, g) == pytest.approx(min(p_el, most), rel=1e-9, abs=1e-6)


def test_a_stopping_engines_rounding_speed_gives_a_finite_loss(loco744, hybrid744):
    """An engine stopping by friction may end a step at -1e-17 rad/s; the iron loss's speed^1.5 must not turn
    that into NaN (0 x NaN would then reach the bus: the MPC on duty 5 failed so before the fix)."""
    for g in (loco744.generator, hybrid744.generator):
        assert math.isfinite(generator.loss_W(-1e-17, 0.0, g))
        assert math.isfinite(generator.electric_power_W(-1e-17, 0.0, g))

"""Hand calculations for each component, with the reason for each tolerance."""
import math

import pytest

from sim.cases.engines import read_bsfc_map
from sim.components import battery, engine, generator, motor, vehicle
from tests.conftest import CASES

RPM = math.pi / 30


def test_generator_is_95_percent_at_its_nominal_point(hybrid744):
    """GSV 280: 400 V, 722 A, cos phi 0.8, 95 % (Table II). At (omega_n, M_n) eq. 32 must give 0.95 and the
    electric output sqrt(3) U I cos phi = 400.2 kW (rounding only: 1e-12)."""
    g = hybrid744.generator
    p_el = math.sqrt(3) * 400 * 722 * 0.8
    assert generator.electric_power_W(g.rated_speed_radps, g.rated_torque_Nm, g) == pytest.approx(p_el, rel=1e-12)
    assert generator.efficiency(g.rated_speed_radps, g.rated_torque_Nm, g) == pytest.approx(0.95, rel=1e-12)
    # eqs. 26-27: equal halves of the nominal loss p_el / 0.95 - p_el = 21.06 kW
    assert g.noload_loss_W == pytest.approx(0.5 * (p_el / 0.95 - p_el), rel=1e-12)


@pytest.mark.parametrize("p_el", [-5e4, 0.0, 1e5, 3.9e5])
@pytest.mark.parametrize("rpm", [600, 1500, 2100])
def test_generator_inverse_map(hybrid744, p_el, rpm):
    """M = f(omega, P_el) inverts eq. 31 in both quadrants (closed form: 1e-9 relative)."""
    g = hybrid744.generator
    m = generator.torque_for_power_Nm(rpm * RPM, p_el, g)
    assert generator.electric_power_W(rpm * RPM, m, g) == pytest.approx(p_el, rel=1e-9, abs=1e-6)


def test_motor_nominal_point(hybrid744):
    """At rated speed and torque with 750 V DC, U1 = U1n and eq. 14 gives sqrt(3) U1n I1n cos phi_n
    (530 V, 485 A, 0.87 -> 387.3 kW): the split 0.6/0.4 of eqs. 21-22 must add up (1e-12)."""
    m = hybrid744.motor
    m_n = m.rated_power_W / m.rated_speed_radps
    p_el = motor.electric_power_W(m_n, m.rated_speed_radps, 750.0, m)
    assert p_el == pytest.approx(math.sqrt(3) * 530 * 485 * 0.87, rel=1e-12)
    assert m.joule_loss_W / (m.joule_loss_W + m.noload_loss_W) == pytest.approx(0.6, rel=1e-12)


def test_motor_noload_loss_cubic_below_base_speed_then_linear(hybrid744):
    """Eq. 16 with eq. 20: below base speed U1 ~ omega, so P0 ~ omega^3; above, U1 = U1n and P0 ~ omega."""
    m = hybrid744.motor
    w = m.rated_speed_radps
    p0n = motor.noload_loss_W(w, 900.0, m)
    assert motor.noload_loss_W(0.5 * w, 900.0, m) == pytest.approx(p0n / 8, rel=1e-12)
    assert motor.noload_loss_W(2.0 * w, 900.0, m) == pytest.approx(2 * p0n, rel=1e-12)


def test_motor_field_weakening_by_low_bus_voltage(hybrid744):
    """A sagging bus (600 V -> U1max = 424 V < U1n) weakens the field: more Joule loss for the same torque."""
    m = hybrid744.motor
    w, t = m.rated_speed_radps, 2000.0
    assert motor.electric_power_W(t, w, 600.0, m) > motor.electric_power_W(t, w, 800.0, m)


@pytest.mark.parametrize("p_el", [-2.5e5, -1e4, 0.0, 5e4, 3.8e5])
@pytest.mark.parametrize("w", [5.0, 80.0, 157.0, 280.0])
def test_motor_forward_backward_are_inverses(hybrid744, p_el, w):
    """Eqs. 17/19 invert eq. 14 (closed form: 1e-9). A recuperation beyond the largest the motor can
    return at that speed gives that largest one instead (the vertex of the quadratic)."""
    m = hybrid744.motor
    t = motor.torque_from_electric_Nm(p_el, w, 750.0, m)
    a = motor.joule_coeff_W_per_Nm2(w, 750.0, m)
    p_min = -w * w / (4 * a) + motor.noload_loss_W(w, 750.0, m)
    expected = max(p_el, p_min)
    assert motor.electric_power_W(t, w, 750.0, m) == pytest.approx(expected, rel=1e-9, abs=1e-6)


def test_engine_fuel_matches_the_map_within_2_percent(loco744, hybrid744):
    """Paper: the model's fuel is within 2 % of the manufacturer's along the load curve. Our map is the
    scaled BSFC table; at its nodes (torque > 0, below full load) fuel rate must equal BSFC x power within 2 %."""
    rpm, maxtrq, torque, bsfc = read_bsfc_map(CASES / "maps" / "cat_c15_bsfc_map.csv")
    e = hybrid744.engine
    worst = 0.0
    for i, n in enumerate(rpm):
        for j, t in enumerate(torque):
            if t > maxtrq[i]:
                continue
            tt = t * e.maxtrq_Nm.max() / maxtrq.max()
            w = n * RPM
            expected = bsfc[i, j] * 1e-3 / 3.6e6 * tt * w
            got = engine.fuel_rate_kgps(w, tt, 1.0, e)
            worst = max(worst, abs(got / expected - 1))
    assert worst < 0.02


def test_engine_idle_fuel_of_the_3508_is_the_manufacturers(loco744):
    """Table I: 4.5 l/h at 600 rpm idle (zero torque). The zero-torque column is calibrated to it (1e-9)."""
    e = loco744.engine
    lph = engine.fuel_rate_kgps(600 * RPM, 0.0, 1.0, e) * 3600 / (e.fuel_density_kgpm3 / 1000)
    assert lph == pytest.approx(4.5, rel=1e-9)


def test_engine_friction_of_the_3508(loco744):
    """Chen-Flynn at 600 rpm: c_m = 0.19 * 62.83 / pi = 3.8 m/s, fmep = 0.25 + 0.005*140 + 0.09*3.8 +
    0.0009*3.8^2 = 1.305 bar, M_f = fmep V_d / (4 pi) with V_d = 34.5 dm3 -> 358 N m (hand: 0.5 %)."""
    e = loco744.engine
    cm = 0.19 * 600 * RPM / math.pi
    fmep = (0.25 + 0.005 * 140 + 0.09 * cm + 0.0009 * cm ** 2) * 1e5
    vd = 8 * math.pi / 4 * 0.17 ** 2 * 0.19
    assert engine.friction_torque_Nm(600 * RPM, e) == pytest.approx(fmep * vd / (4 * math.pi), rel=1e-12)
    assert engine.friction_torque_Nm(600 * RPM, e) == pytest.approx(358, rel=0.005)


def test_engine_reaches_the_required_speed_when_not_limited(hybrid744):
    """Eqs. 1-10: without limitation the speed equals the required speed after one step, and the load
    gets its full torque (exact up to rounding)."""
    e = hybrid744.engine
    w1, t3, m_dyn, m_load, wm = engine.engine_step(1000 * RPM, 1.0, 1010 * RPM, 500.0, 0.1, e)
    assert w1 == pytest.approx(1010 * RPM, rel=1e-12)
    assert m_load == pytest.approx(500.0, rel=1e-12)
    assert m_dyn == pytest.approx(e.inertia_kgm2 * 10 * RPM / 0.1, rel=1e-12)


def test_engine_proportional_limiting_at_full_load(hybrid744):
    """Eq. 8: asked for more than the full-load torque, dynamic and load torque are cut by the same ratio."""
    e = hybrid744.engine
    w0 = 1200 * RPM
    m_req, w_req = 2500.0, 1400 * RPM
    w1, t3, m_dyn, m_load, wm = engine.engine_step(w0, 1.0, w_req, m_req, 0.1, e)
    t1 = m_req + e.inertia_kgm2 * (w_req - w0) / 0.1
    assert t3 == pytest.approx(engine.max_torque_Nm(w0, e), rel=1e-12)
    assert m_load / m_req == pytest.approx(t3 / t1, rel=1e-12)
    assert w0 < w1 < w_req


def test_engine_off_decays_by_friction(loco744):
    """Off: no fuel, the speed falls by M_f dt / J per step (eq. 10 with T3 = -M_f)."""
    e = loco744.engine
    w0 = 1500 * RPM
    w1, t3, m_dyn, m_load, wm = engine.engine_step(w0, 0.0, 0.0, 0.0, 0.1, e)
    assert w1 == pytest.approx(w0 - engine.friction_torque_Nm(w0, e) * 0.1 / e.inertia_kgm2, rel=1e-12)
    assert m_load == 0.0
    assert engine.fuel_rate_kgps(wm, t3, 0.0, e) == 0.0


def _iterate_eq_11_12(p_W, soc, b, n=200):
    """The paper's iteration: U from eq. 11 with the last current, I = P / U (eq. 12)."""
    i = 0.0
    for _ in range(n):
        u = battery.terminal_voltage_V(i, soc, b)
        i = p_W / u
    return i


@pytest.mark.parametrize("p_W", [-8e5, -1e5, 0.0, 2e5, 9e5])
def test_battery_closed_form_is_the_fixed_point_of_eqs_11_12(hybrid744, p_W):
    """The paper iterates eqs. 11-12; our closed form must be its fixed point (1e-9), and the terminal
    power U I must equal the request (1e-9)."""
    b = hybrid744.battery
    i = battery.current_A(p_W, 0.6, b)
    assert i == pytest.approx(_iterate_eq_11_12(p_W, 0.6, b), rel=1e-9, abs=1e-9)
    assert battery.terminal_voltage_V(i, 0.6, b) * i == pytest.approx(p_W, rel=1e-9, abs=1e-6)


def test_battery_pack_numbers(hybrid744):
    """326 s x 12 p x 23 Ah x 2.3 V = 206.9 kWh; R = 326 x 1.2 mOhm / 12 = 32.6 mOhm; 5C = 1380 A."""
    b = hybrid744.battery
    assert b.capacity_J == pytest.approx(326 * 12 * 23 * 2.3 * 3600.0, rel=1e-12)
    assert battery.resistance_ohm(b) == pytest.approx(326 * 1.2e-3 / 12, rel=1e-12)
    p_dis, p_ch = battery.power_limits_W(0.95, 0.1, b)
    u = battery.open_circuit_V(0.95, b)
    r = battery.resistance_ohm(b)
    assert p_dis == pytest.approx(u * 1380 - r * 1380 ** 2, rel=1e-12)
    assert 0.0 < p_ch  # 95 % is the start of the charge derating: full current still allowed
    assert battery.power_limits_W(1.0, 0.1, b)[1] == 0.0  # full: no charging
    assert battery.power_limits_W(0.10, 0.1, b)[0] == 0.0  # at the bottom of the window: no discharge


def test_adhesion_curtius_kniffler():
    """mu(0) = 7.5 / 44 + 0.161 = 0.33145; at 36 km/h 7.5 / 80 + 0.161 = 0.2548."""
    assert vehicle.adhesion_coefficient(0.0) == pytest.approx(7.5 / 44 + 0.161, rel=1e-12)
    assert vehicle.adhesion_coefficient(10.0) == pytest.approx(0.254750, rel=1e-6)


def test_constant_force_motion_is_analytic():
    """Eq. 35 with the trapezoid distance is exact for constant acceleration: after n steps
    v = a t and s = a t^2 / 2 (rounding only), also for a deceleration to standstill."""
    m_eff, force = 8.88e4, 2.0e4
    a = vehicle.acceleration_mps2(force, 0.0, m_eff)
    v, s = 0.0, 0.0
    for _ in range(1000):
        v, d, stops = vehicle.step_kinematics(v, a, 0.1)
        s += d
    assert v == pytest.approx(a * 100.0, rel=1e-12)
    assert s == pytest.approx(0.5 * a * 100.0 ** 2, rel=1e-10)
    v0, s = v, 0.0
    for _ in range(2000):
        v, d, stops = vehicle.step_kinematics(v, -a, 0.1)
        s += d
    assert v == 0.0
    assert s == pytest.approx(v0 ** 2 / (2 * a), rel=1e-10)


def test_running_resistance_hand_calculation(loco744):
    """Loco 74 t at 36 km/h: 2.5 + 0.0006*36^2 = 3.2776 N/kN -> 74 * 9.81 * 3.2776 = 2379 N; plus 500 t of
    loaded T4 wagons: 1.3 + 0.00033*36^2 = 1.7277 N/kN -> 500 * 9.81 * 1.7277 = 8474 N."""
    t4 = loco744.wagons.resistance_N_per_kN[1]
    f = vehicle.running_resistance_N(10.0, 74e3, loco744.loco.resistance_N_per_kN, 500e3, t4)
    assert f == pytest.approx(74 * 9.81 * 3.2776 + 500 * 9.81 * 1.7277, rel=1e-4)


@pytest.mark.parametrize("radius, r_hand", [(190.0, 500.0 / 160.0), (500.0, 650.0 / 445.0), (300.0, 650.0 / 245.0),
                                            (299.0, 500.0 / 269.0), (0.0, 0.0)])
def test_curve_resistance_by_roeckl(radius, r_hand):
    """Roeckl, standard gauge: 650 / (R - 55) N/kN for R >= 300 m, 500 / (R - 30) below; 0 m is straight.
    190 m (a 1:9 turnout): 3.125 N/kN; 500 m: 1.461 N/kN; the branches meet 300 m at 2.653 and 1.859 N/kN.
    On a 524 t train in the 190 m curve: 524 t * 9.81 * 3.125 = 16.06 kN. Closed forms: rounding only."""
    assert vehicle.curve_resistance_N_per_kN(radius) == pytest.approx(r_hand, rel=1e-14, abs=0.0)
    assert vehicle.curve_force_N(524e3, radius) == pytest.approx(524 * 9.81 * r_hand, rel=1e-14, abs=0.0)


def test_starting_resistance_at_rest_and_above_its_fade_out():
    """1.0 N/kN locomotive (74 t) and 1.0 N/kN wagons (450 t) fading out at 1 km/h: at rest
    (74 + 450) * 9.81 * 1.0 = 5140 N; at 0.5 km/h half of it; at and above 1 km/h nothing."""
    fade = 1.0 / 3.6
    full = vehicle.starting_resistance_N(0.0, 74e3, 1.0, 450e3, 1.0, fade)
    assert full == pytest.approx(524 * 9.81, rel=1e-14)
    assert vehicle.starting_resistance_N(0.5 * fade, 74e3, 1.0, 450e3, 1.0, fade) == pytest.approx(0.5 * full,
                                                                                                   rel=1e-12)
    for v in (fade, 2.0 * fade, 10.0):
        assert vehicle.starting_resistance_N(v, 74e3, 1.0, 450e3, 1.0, fade) == 0.0
    assert vehicle.starting_resistance_N(0.0, 74e3, 0.0, 450e3, 0.0, fade) == 0.0   # the switch: off

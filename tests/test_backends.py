"""Every component equation evaluated through the compiled (numba), numpy and CasADi backends at random
points must agree: they are the same source text, so any difference is a backend primitive that
behaves differently (tolerance 1e-9 relative: double rounding only)."""
import casadi as ca
import numpy as np
import pytest

from sim import xp_casadi, xp_numpy
from sim.backend import _REGISTRY, on
from sim.components import (
    aux,
    battery,
    bus,
    engine,
    engine_control,
    generator,
    genset,
    motor,
    vehicle,
    wear,
)

RNG = np.random.default_rng(7)


def cases_for(v):
    """(equation, argument sampler) for every equation; samplers give points inside the limits."""
    e, g, m, b, a = v.engine, v.generator, v.motor, v.battery, v.aux
    U = lambda lo, hi: float(RNG.uniform(lo, hi))  # noqa: E731
    w_e = lambda: U(e.idle_speed_radps, e.max_speed_radps)  # noqa: E731
    w_m = lambda: U(0.0, 300.0)  # noqa: E731
    abc = v.loco.resistance_N_per_kN
    # a wound-field alternator on the hybrid's rating (the 744's shares): its engine runs above the generator's
    # rated speed, so the flux-weakened range (flux < 1) is sampled too
    gw = g._replace(noload_loss_W=0.2 * g.noload_loss_W, iron_loss_W=0.4 * g.noload_loss_W,
                    excitation_loss_W=0.4 * g.noload_loss_W, reactance_pu=2.0, rated_sin_phi=0.436, bus_flux_pu=1.0)
    return [
        (vehicle.specific_resistance_N_per_kN, lambda: (U(0, 25), abc)),
        (vehicle.running_resistance_N, lambda: (U(0, 25), 74e3, abc, U(0, 2e6), v.wagons.resistance_N_per_kN[1])),
        (vehicle.grade_force_N, lambda: (U(7e4, 2e6), U(-10, 10))),
        (vehicle.starting_resistance_N_per_kN, lambda: (U(0, 0.6), U(0, 5), 0.28)),
        (vehicle.starting_resistance_N, lambda: (U(0, 0.6), 74e3, U(0, 5), U(0, 2e6), U(0, 5), 0.28)),
        (vehicle.curve_resistance_N_per_kN, lambda: (float(RNG.choice([0.0, U(100, 300), U(300, 5000)])),)),
        (vehicle.curve_force_N, lambda: (U(7e4, 2e6), U(100, 5000))),
        (vehicle.adhesion_coefficient, lambda: (U(0, 25),)),
        (vehicle.adhesion_limit_N, lambda: (U(0, 25), 74e3)),
        (vehicle.effective_mass_kg, lambda: (74e3, 1.2, U(0, 2e6), 1.08)),
        (vehicle.acceleration_mps2, lambda: (U(-2e5, 2e5), U(0, 5e4), U(8e4, 2e6))),
        (vehicle.step_kinematics, lambda: (U(0, 25), U(-1, 1), 0.1)),
        (motor.three_phase_power_W, lambda: (U(300, 900), U(100, 1000), U(0.7, 1.0))),
        (motor.terminal_voltage_V, lambda: (w_m(), U(600, 900), m)),
        (motor.flux_ratio, lambda: (w_m(), U(600, 900), m)),
        (motor.noload_loss_W, lambda: (w_m(), U(600, 900), m)),
        (motor.joule_coeff_W_per_Nm2, lambda: (w_m(), U(600, 900), m)),
        (motor.electric_power_W, lambda: (U(-4000, 5000), w_m(), U(600, 900), m)),
        (motor.torque_from_electric_Nm, lambda: (U(-2e5, 3.6e5), U(5, 300), U(600, 900), m)),
        (motor.max_torque_Nm, lambda: (w_m(), m)),
        (motor.shaft_speed_radps, lambda: (U(0, 25), m)),
        (motor.motor_torque_for_force_Nm, lambda: (U(-2.5e5, 2.5e5), m)),
        (motor.force_for_motor_torque_N, lambda: (U(-5000, 5000), m)),
        (motor.max_force_N, lambda: (U(0, 25), m)),
        (motor.converter_dc_power_W, lambda: (U(-1e6, 1e6), m)),
        (motor.converter_ac_power_W, lambda: (U(-1e6, 1e6), m)),
        (motor.traction_dc_power_W, lambda: (U(-2e5, 2.5e5), U(0.5, 25), U(600, 900), 1.0, m)),
        (motor.force_for_dc_power_N, lambda: (U(-8e5, 1.2e6), U(0.5, 25), U(600, 900), m)),
        (generator.loss_W, lambda: (w_e(), U(-500, 2600), g)),
        (generator.electric_power_W, lambda: (w_e(), U(-500, 2600), g)),
        (generator.efficiency, lambda: (w_e(), U(100, 2600), g)),
        (generator.torque_for_power_Nm, lambda: (w_e(), U(-2e4, 3.5e5), g)),
        (generator.flux_pu, lambda: (w_e(), gw)),
        (generator.loss_coefficients, lambda: (w_e(), gw)),
        (generator.loss_W, lambda: (w_e(), U(-500, 2600), gw)),
        (generator.electric_power_W, lambda: (w_e(), U(-500, 2600), gw)),
        (generator.torque_for_power_Nm, lambda: (w_e(), U(-2e4, 3.5e5), gw)),
        (genset.steady_genset, lambda: (U(0, 3.9e5), e, gw)),
        (generator.rectifier_dc_power_W, lambda: (U(-1e5, 4e5), g)),
        (generator.rectifier_ac_power_W, lambda: (U(-1e5, 4e5), g)),
        (engine.max_torque_Nm, lambda: (w_e(), e)),
        (engine.friction_torque_Nm, lambda: (w_e(), e)),
        (engine.fuel_rate_kgps, lambda: (w_e(), U(-300, 2500), 1.0, e)),
        (engine.engine_step, lambda: (w_e(), 1.0, w_e(), U(0, 2500), 0.1, e)),
        (engine_control.ramp_W, lambda: (U(0, 4e5), U(0, 4e5), 0.1, e)),
        (engine_control.optimal_speed_radps, lambda: (U(0, 4e5), e)),
        (engine_control.operating_speed_radps, lambda: (U(-1e4, 4.5e5), e)),
        (genset.genset_at_speed, lambda: (w_e(), U(0, 3.5e5), e, g)),
        (genset.steady_genset, lambda: (U(0, 3.9e5), e, g)),
        (battery.open_circuit_V, lambda: (U(0, 1), b)),
        (battery.resistance_ohm, lambda: (b,)),
        (battery.current_A, lambda: (U(-1e6, 1e6), U(0.1, 1), b)),
        (battery.current_at_A, lambda: (U(-1e6, 1e6), U(600, 900), U(0.01, 0.1))),
        (battery.terminal_voltage_V, lambda: (U(-1400, 1400), U(0.1, 1), b)),
        (battery.power_limits_W, lambda: (U(0.1, 1), 0.1, b)),
        (battery.soc_after, lambda: (U(0.1, 1), U(-1400, 1400), 0.1, b)),
        (bus.battery_power_W, lambda: (U(-1e6, 1e6), U(0, 5e4), U(0, 4e5), U(0, 8e5))),
        (aux.aux_power_W, lambda: (1.0, float(RNG.integers(0, 2)), U(0, 4e5), 4.03e5, U(-1e6, 1e6), 1.46e6, 1.0,
                                   U(0, 600), a)),
        (aux.standby_saving_W, lambda: (U(0, 600), U(-1e6, 1e6), 1.46e6, 4.03e5, a)),
        (aux.engine_aux_W, lambda: (float(RNG.integers(0, 2)), U(-1e4, 4.5e5), e, m, a)),
        (aux.reservoir_pressure_bar, lambda: (U(8, 10), 1.0, 10.0, U(0, 1e6), 0.1, a)),
        (aux.compressor_state, lambda: (U(8, 10.5), 1.0, a)),
        (wear.wear_rate_proxy_per_s, lambda: (U(-1.2e6, 1.2e6), b.capacity_J, v.battery_ageing, U(1e-3, 0.1))),
    ]


def _flat(x):
    return [float(v) for v in (x if isinstance(x, tuple) else (x,))]


def test_every_equation_is_covered(hybrid744):
    covered = {fn.py_func for fn, _ in cases_for(hybrid744)}
    missing = [f.__module__ + "." + f.__name__ for f in _REGISTRY if f not in covered]
    assert not missing, f"equations without a backend parity test: {missing}"
    assert len(cases_for(hybrid744)) == N_CASES


N_CASES = 63


@pytest.mark.parametrize("index", range(N_CASES))
def test_backends_agree(hybrid744, index):
    fn, sample = cases_for(hybrid744)[index]
    f_np = on(fn, xp_numpy)
    f_ca = on(fn, xp_casadi)
    for _ in range(20):
        args = sample()
        ref = _flat(fn(*args))
        got_np = _flat(tuple(np.asarray(r).item() for r in (f_np(*args) if isinstance(f_np(*args), tuple) else (f_np(*args),))))
        got_ca = f_ca(*args)
        got_ca = _flat(tuple(float(ca.DM(r)) for r in (got_ca if isinstance(got_ca, tuple) else (got_ca,))))
        np.testing.assert_allclose(got_np, ref, rtol=1e-9, atol=1e-9, err_msg=f"numpy vs numba: {fn.py_func.__name__}{args[:-1]}")
        np.testing.assert_allclose(got_ca, ref, rtol=1e-9, atol=1e-9, err_msg=f"casadi vs numba: {fn.py_func.__name__}{args[:-1]}")


def test_casadi_traces_symbolically(hybrid744):
    """The traction chain becomes a CasADi expression with an exact gradient (checked against a central
    difference, tolerance 1e-5 relative: the difference quotient's own error)."""
    f = ca.MX.sym("f")
    expr = on(motor.traction_dc_power_W, xp_casadi)(f, 5.0, 750.0, 1.0, hybrid744.motor)
    fun = ca.Function("p", [f], [expr, ca.jacobian(expr, f)])
    p0, dp = (float(x) for x in fun(1.0e5))
    h = 1.0
    fd = (float(fun(1.0e5 + h)[0]) - float(fun(1.0e5 - h)[0])) / (2 * h)
    assert abs(dp - fd) <= 1e-5 * abs(fd)
    assert p0 > 1.0e5 * 5.0  # DC power exceeds wheel power: the chain has losses


def test_casadi_tables_are_kept_by_value_and_bounded(hybrid744):
    """The CasADi backend's interpolant cache: two vehicles whose fuel maps differ only in their values
    (same shapes, and a freed map's id free for the next) each get their own table; equal tables share one;
    however many tables go through it, the cache holds at most ``TABLE_CACHE_SIZE``."""
    fuel = on(engine.fuel_rate_kgps, xp_casadi)
    w, trq = 150.0, 1200.0
    base = float(fuel(w, trq, 1.0, hybrid744.engine))
    for scale in (1.1, 1.2, 1.3):                         # each map freed before the next is made
        eng = hybrid744.engine._replace(fuel_rate_kgps=hybrid744.engine.fuel_rate_kgps * scale)
        assert float(fuel(w, trq, 1.0, eng)) == pytest.approx(base * scale, rel=1e-12)
        del eng
    n = len(xp_casadi._TABLES)
    copy = hybrid744.engine._replace(fuel_rate_kgps=hybrid744.engine.fuel_rate_kgps.copy())
    assert float(fuel(w, trq, 1.0, copy)) == base and len(xp_casadi._TABLES) == n   # equal values: same entry
    xs = np.linspace(0.0, 1.0, 5)
    for k in range(xp_casadi.TABLE_CACHE_SIZE + 20):
        assert float(xp_casadi.interp1(0.5, xs, xs * k)) == pytest.approx(0.5 * k)
        assert len(xp_casadi._TABLES) <= xp_casadi.TABLE_CACHE_SIZE
    assert float(fuel(w, trq, 1.0, hybrid744.engine)) == base   # evicted and rebuilt: the same table

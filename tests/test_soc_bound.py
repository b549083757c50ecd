"""The SOC-aware lower bound (``ems.optimal.soc_bound``): never below the SOC-blind bound, and strictly above
it where the SOC window binds (a hand case)."""
import numpy as np

from ems.optimal.bound import lower_bound
from ems.optimal.bound_demand import BoundDemand
from ems.optimal.envelopes import fuel_lines
from ems.optimal.soc_bound import soc_lower_bound


def _full_battery_case(vehicle):
    """A battery 0.1 % below the top of its window, one minute of braking at 300 kW (18 MJ on offer), then
    one minute of motoring at 300 kW, ending at the start SOC; no aux, no compressor."""
    bat = vehicle.battery._replace(soc_initial=vehicle.battery.soc_max - 0.001)
    veh = vehicle._replace(battery=bat)
    n, dt = 1200, 0.1
    d = np.concatenate([np.full(n // 2, -300e3), np.full(n // 2, 300e3)])
    dem = BoundDemand(d_W=d, a_W=np.zeros(n), compressor_J=0.0, soc0=bat.soc_initial, soc_end=bat.soc_initial,
                      soc_lo=bat.soc_min, soc_hi=bat.soc_max, sim_dt_s=dt, trajectory="brake then motor", steps=n)
    return veh, dem


def test_a_full_battery_cannot_store_the_braking(hybrid744):
    """The SOC-blind bound stores the minute of braking and spends it on the minute of motoring, so it asks
    the engine only for the battery's losses. The battery has room for 0.1 % of its 745 MJ (0.75 MJ) and
    the plant derates its charge to nothing at the top: every split must make at least 18 MJ - 0.75 MJ of
    the motoring with the engine, at no better than the best fuel per DC joule of the generator set's
    estimate (``fuel_lines``: F(P) / P, least at some P). The SOC bound sees the window (constraints 3, 5), so
    it is strictly tighter; it is at least 90 % of that hand figure (its interval duals' price grid reaches
    0.4 kg/kWh, above the generator set's marginal fuel, and its only other slack is the engine's ramp and
    cooling, a few per cent of a minute's fuel)."""
    veh, dem = _full_battery_case(hybrid744)
    flat = lower_bound(veh, dem).lower_bound_kg
    sb = soc_lower_bound(veh, dem, interval_s=10.0, cell_soc=None)
    fl = fuel_lines(veh, dem.sim_dt_s)
    p = np.linspace(1e3, fl.p_max_W, 4001)
    best_kg_per_J = float(np.min(np.max(fl.a[None, :] + fl.c[None, :] * p[:, None], axis=1) / p))
    hand = (300e3 * 60.0 - 0.001 * veh.battery.capacity_J) * best_kg_per_J
    assert sb.lower_bound_kg >= flat
    assert sb.lower_bound_kg > flat + 0.5 * hand, (flat, sb.lower_bound_kg, hand)
    assert sb.lower_bound_kg >= 0.9 * hand, (sb.lower_bound_kg, hand)
    assert sb.soc.max() <= veh.battery.soc_max + 1e-9


def test_never_below_the_flat_bound_and_below_the_dp_on_the_short_duty(hybrid744):
    """On examples/short_duty.toml (the reference run's trajectory, at the start SOC): the SOC bound is at least
    the SOC-blind one (its constraint 7 is that bound; 1e-9 kg: the LP's feasibility tolerance) and at most
    the DP's figure at the start SOC (a bound of every split; the DP's grid error, 0.2 %, is the only
    allowance)."""
    import ems
    from ems.optimal.bound import reference_bound
    from ems.optimal.demand import reference_run
    from ems.optimal.soc_bound import reference_soc_bound
    duty = ems.load_duty("examples/short_duty.toml")
    run = reference_run(hybrid744, duty)
    flat = reference_bound(run).lower_bound_kg
    sb = reference_soc_bound(run, cell_soc=None).lower_bound_kg
    assert sb >= flat - 1e-9
    dp = ems.optimize(hybrid744, duty, "dp", grid_tolerance=False)
    assert sb <= dp.to_dict()["fuel_soc_corrected_kg"] * (1 + 0.002)

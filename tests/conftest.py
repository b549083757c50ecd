from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
CASES = ROOT / "cases"
DUTIES = sorted((CASES / "duties").glob("duty*.toml"))


def write_duty(tmp_path, body, name="case"):
    """A duty file written from ``body`` (its TOML without the name) and loaded."""
    from sim.cases.duties import load_duty
    p = tmp_path / f"{name}.toml"
    p.write_text(f'name = "{name}"\n' + body)
    return load_duty(p)


def one_string(vehicle):
    """``vehicle`` with one of its parallel battery strings (the hybrid 744: 1 of 12, 17 kWh, 86 kW at 5C)."""
    bat = vehicle.battery
    k = bat.n_parallel
    return vehicle._replace(battery=bat._replace(n_parallel=1, capacity_J=bat.capacity_J / k,
                                                 max_discharge_current_A=bat.max_discharge_current_A / k,
                                                 max_charge_current_A=bat.max_charge_current_A / k))


@pytest.fixture(scope="session")
def loco744():
    from sim.cases.vehicles import load_vehicle
    return load_vehicle(CASES / "vehicles" / "loco744.toml")


@pytest.fixture(scope="session")
def hybrid744():
    from sim.cases.vehicles import load_vehicle
    return load_vehicle(CASES / "vehicles" / "hybrid744.toml")


@pytest.fixture(scope="session")
def plans(hybrid744):
    """The NLP plan and its replay on every shipped duty, with both hybrid rules' runs (about 15 s a duty);
    shared by the NLP and the DP/bound tests."""
    from ems.optimal.optimize import plan_and_replay
    from ems.registry import make_controller
    from sim.cases.duties import load_duty
    from sim.simulator import simulate
    out = {}
    for path in DUTIES:
        duty = load_duty(path)
        plan, replay, report = plan_and_replay(hybrid744, duty)
        rules = {s: simulate(hybrid744, duty, make_controller(s, hybrid744)).summary()
                 for s in ("diesel-preferred", "battery-preferred")}
        out[path.stem] = (plan, replay, report, rules)
    return out


@pytest.fixture(scope="session")
def dp_duty6(plans, hybrid744):
    """The DP of duty 6 (the shortest shipped duty) at 1 s: refined from 301 to 1201 SOC points whatever the
    tolerance (301, 601, 1201), and with the default options; shared by the DP and the NLP tests."""
    from ems.optimal.dp import DpOptions, solve
    demand = plans["duty6"][0].demand
    ladder = solve(hybrid744, demand, DpOptions(soc_points=301, tolerance_rel=0.0, max_soc_points=1201))
    return ladder, solve(hybrid744, demand)

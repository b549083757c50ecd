"""Depot charging (``ems.depot``, a hybrid rule's ``depot_charge`` option): the run's SOC deficit is charged from
the grid instead of by the engine, and the shift's energy balance closes with the electricity in it."""
import json

import pytest

from ems import depot
from ems.cli import main
from ems.registry import make_controller
from sim.simulator import simulate
from tests.conftest import CASES, write_duty

J_PER_KWH = 3.6e6

# two light-engine moves on a level track: a few minutes, the battery alone (battery-preferred, engine off)
SHORT = """[track]
grade = [[0.0, 0.0]]
speed_limit = [[0.0, 40.0]]
[start]
position_m = 0.0
dwell_s = 10.0
[[move]]
to_m = 1500.0
dwell_s = 60.0
[[move]]
to_m = 0.0
dwell_s = 10.0
"""


def test_a_charge_from_the_grid_by_hand(hybrid744):
    """From 50 % to the start SOC (95 %) at 150 kW: the battery stores 0.45 of its 206.9 kWh; its terminals
    take that plus its Joule loss, R I^2 (R = 326 x 1.2 mOhm / 12 = 32.6 mOhm; at about 200 A, 1.3 kW: well
    under 1 % of 150 kW); the grid gives the terminal energy over the charger's 0.95; the charge takes the
    terminal energy over 150 kW (the battery's own limit is higher below 95 %)."""
    bat = hybrid744.battery
    c = depot.depot_charge(bat, 0.5, 150e3, 0.95)
    assert c.stored_J == pytest.approx(0.45 * bat.capacity_J, rel=1e-12)   # the last step ends on the SOC
    terminal = c.stored_J + c.battery_loss_J
    assert c.grid_J == pytest.approx(terminal / 0.95, rel=1e-12)
    assert c.charger_loss_J == pytest.approx(0.05 * c.grid_J, rel=1e-12)
    assert 0.001 < c.battery_loss_J / terminal < 0.01
    assert c.s == pytest.approx(terminal / 150e3, rel=1e-9)
    assert depot.depot_charge(bat, 0.95, 150e3, 0.95) == depot.NO_CHARGE      # nothing to charge
    assert depot.depot_charge(bat, 0.97, 150e3, 0.95) == depot.NO_CHARGE      # a surplus stays in the battery


@pytest.fixture(scope="module")
def runs(hybrid744, tmp_path_factory):
    duty = write_duty(tmp_path_factory.mktemp("depot"), SHORT, name="short")
    return {d: simulate(hybrid744, duty, make_controller("battery-preferred", hybrid744, soc_start=0.9,
                                                         depot_charge=d)) for d in (0, 1)}, duty


def test_the_depot_charges_what_the_engine_would(runs):
    """Both runs drive the same duty on the battery (SOC above 0.9: the engine stays off); without the depot the
    engine starts after the duty and charges back to 95 % (fuel, after-duty time); with it the run ends at the
    duty's end, below 95 %, on no fuel, and the grid makes the deficit good."""
    by, _ = runs
    a, b = by[0].summary(), by[1].summary()
    assert a["engine_starts"] == 1 and a["fuel_kg"] > 0.0 and a["soc_end"] == pytest.approx(0.95, abs=2e-4)
    assert b["engine_starts"] == 0 and b["fuel_kg"] == 0.0 and b["after_duty_s"] < 1.0 and b["soc_end"] < 0.945


def test_a_depot_shift_balances_with_its_electricity(runs):
    """The run's own balance closes (the simulator's); with the charge added (grid in, charger and battery losses
    out, the stored energy back to where it began) it still closes, and the charge stores exactly what the run
    took out of the battery."""
    run = runs[0][1]
    from sim.cases.economics import load_economics
    econ = load_economics(CASES / "economics" / "cz_2024.toml")
    keys, charge = depot.run_keys(run, econ)
    s = run.summary()
    assert keys["fuel_soc_corrected_kg"] == s["fuel_kg"] == 0.0 and keys["recharge_kg"] == 0.0
    assert charge.stored_J / J_PER_KWH == pytest.approx(-s["battery_energy_change_kWh"], rel=1e-9)
    bal = depot.shift_balance(run, charge)
    assert bal["terms_kWh"]["battery_internal"] == pytest.approx(0.0, abs=1e-9)  # back to the start SOC
    assert bal["terms_kWh"]["grid"] == keys["depot_grid_kWh"] > 0.0
    assert keys["shift_energy_balance_rel"] == bal["relative_residual"] < 1e-9


def test_ems_simulate_reports_the_depot_and_its_electricity(runs, capsys, monkeypatch):
    duty = runs[1]
    monkeypatch.chdir(CASES.parent)
    argv = ["simulate", "--vehicle", "cases/vehicles/hybrid744.toml", "--duty", str(duty.path), "--strategy",
            "battery-preferred", "--option", "soc_start=0.9", "--option", "depot_charge=1", "--json"]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["electricity_kWh"] == pytest.approx(out["depot_grid_kWh"], rel=1e-12)
    assert out["depot_grid_kWh"] > 0.0 and out["fuel_kg"] == 0.0
    assert out["electricity_cost_eur"] == pytest.approx(0.18 * out["depot_grid_kWh"], rel=1e-12)
    assert out["co2_kg"] == pytest.approx(0.43 * out["depot_grid_kWh"], rel=1e-12)   # no fuel: the grid's CO2
    assert out["shift_energy_balance_rel"] < 1e-9
    # an economics file without [depot] cannot charge at the depot: one line, exit 2, before the run
    text = (CASES / "economics" / "cz_2024.toml").read_text()
    no_depot = duty.path.parent / "no_depot.toml"
    no_depot.write_text(text[:text.index("[depot]")] + text[text.index("[finance]"):])
    assert main([*argv, "--economics", str(no_depot)]) == 2
    err = capsys.readouterr().err
    assert "has no [depot] table" in err and len(err.strip().splitlines()) == 1


def test_the_mpc_leaves_its_recharge_to_the_depot(hybrid744):
    """``--option depot_charge=1`` for the MPC: it tracks the optimum whose end SOC is free (the depot charges
    the rest), does not charge after the duty, and its shift is priced with the depot's charge: less fuel
    than the MPC that ends at its start SOC (the grid makes good what its engine would have charged), the
    electricity in the shift's energy balance, which closes."""
    import ems
    duty = ems.load_duty("examples/short_duty.toml")
    plain = ems.run_mpc(hybrid744, duty)
    run = ems.simulate(hybrid744, duty, "mpc", depot_charge=1)
    d = run.to_dict()
    assert run.depot_charged and d["completed"]
    assert d["soc_end"] < hybrid744.battery.soc_initial - 0.005 and d["depot_grid_kWh"] > 0.0
    assert d["fuel_soc_corrected_kg"] == d["fuel_kg"] < plain.fuel_soc_corrected_kg
    assert d["shift_energy_balance_rel"] < 1e-9 and d["electricity_cost_eur"] > 0.0


@pytest.mark.parametrize("strategy", ["ecms", "a-ecms"])
def test_ecms_shifts_can_end_at_the_depot(hybrid744, strategy):
    """ECMS and A-ECMS never charge after the duty; with ``depot_charge=1`` their SOC deficit is the depot's
    grid charge instead of the engine's recharge: the fuel at the start SOC is the run's own, the shift's balance
    with the charge closes."""
    import ems
    run = ems.simulate(hybrid744, ems.load_duty("examples/short_duty.toml"), strategy, depot_charge=1)
    d = run.to_dict()
    assert run.depot_charged and d["fuel_soc_corrected_kg"] == d["fuel_kg"] and d["recharge_kg"] == 0.0
    assert d["depot_grid_kWh"] >= 0.0 and d["shift_energy_balance_rel"] < 1e-9

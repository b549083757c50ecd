"""The command line: JSON keys, exit codes, one-line errors."""
import json
import subprocess
import sys

import pytest

from tests.conftest import CASES, ROOT

KEYS = ["fuel_kg", "fuel_l", "duration_s", "completed", "time_lost_s", "soc_start", "soc_end", "energy_balance_rel",
        "peak_engine_kW", "peak_battery_discharge_kW", "peak_battery_charge_kW", "recuperated_kWh", "engine_starts",
        "engine_on_s", "idle_s", "moving_s", "steps", "wall_s"]


def run(*args):
    return subprocess.run([sys.executable, "-m", "ems.cli", *args], capture_output=True, text=True, cwd=ROOT)


def test_simulate_json_has_the_promised_keys(tmp_path):
    p = run("simulate", "--vehicle", str(CASES / "vehicles" / "hybrid744.toml"), "--duty",
            str(CASES / "duties" / "duty5.toml"), "--strategy", "conventional", "--json", "--out", str(tmp_path))
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    for k in KEYS:
        assert k in out
    assert out["completed"] is True and out["energy_balance_rel"] < 1e-6
    assert (tmp_path / "hybrid744_duty5_conventional.csv").stat().st_size > 1e5
    assert (tmp_path / "hybrid744_duty5_conventional_run.png").is_file()


@pytest.mark.parametrize("args, needle", [
    (["--vehicle", "missing.toml"], "missing.toml: file: does not exist"),
    (["--strategy", "nope"], "--strategy: unknown strategy 'nope'"),
    (["--dt", "-1"], "--dt must be > 0"),
])
def test_bad_input_is_one_line_and_exit_2(args, needle):
    p = run("simulate", *args)
    assert p.returncode == 2
    assert needle in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1
    assert "Traceback" not in p.stderr


def test_unknown_key_in_a_vehicle_is_named(tmp_path):
    text = (CASES / "vehicles" / "loco744.toml").read_text().replace("mass_t = 74 ", "mas_t = 74 ", 1)
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    p = run("simulate", "--vehicle", str(bad))
    assert p.returncode == 2
    assert "locomotive" in p.stderr and ("mas_t" in p.stderr or "mass_t" in p.stderr)

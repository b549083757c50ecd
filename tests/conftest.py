from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
CASES = ROOT / "cases"
DUTIES = sorted((CASES / "duties").glob("duty*.toml"))


@pytest.fixture(scope="session")
def loco744():
    from sim.cases import load_vehicle
    return load_vehicle(CASES / "vehicles" / "loco744.toml")


@pytest.fixture(scope="session")
def hybrid744():
    from sim.cases import load_vehicle
    return load_vehicle(CASES / "vehicles" / "hybrid744.toml")

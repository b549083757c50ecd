"""Tuned on some duties, judged on others (``ems.studies.tuning``, ``ems compare --tune-on``)."""
import subprocess
import sys

from ems.studies.tuning import grid, tune
from tests.conftest import ROOT, write_duty

DUTY = """[track]
grade = [[0.0, 0.0]]
speed_limit = [[0.0, 30.0]]
[start]
dwell_s = 10
[[move]]
to_m = 600.0
hauled_t = 400
wagons = 8
dwell_s = 120
[[move]]
to_m = 0.0
hauled_t = 0
wagons = 0
dwell_s = 10
"""


def test_the_grid_starts_with_the_defaults_and_keeps_its_thresholds_ordered(hybrid744):
    """Every candidate set is a valid option set (the rule's own check), the defaults ({}) come first and
    appear once."""
    from ems.registry import option_problem
    cands = grid("battery-preferred", hybrid744)
    assert cands[0] == {} and cands.count({}) == 1 and len(cands) > 5
    assert all(option_problem("battery-preferred", c) is None for c in cands)
    assert grid("bound", hybrid744) == [{}]     # no free parameters: the defaults only


def test_tune_keeps_the_least_fuel_candidate(tmp_path):
    """The chosen options are those of the candidate with the least fuel at the start SOC (an argmin over the
    reported candidates, exact), never worse than the defaults'."""
    duty = tmp_path / "short.toml"
    write_duty(tmp_path, DUTY, "short")
    out = tune(str(ROOT / "cases/vehicles/hybrid744.toml"), str(ROOT / "cases/vehicles/loco744.toml"),
               [str(duty)], ("battery-preferred",), workers=1, progress=False)
    t = out["battery-preferred"]
    ok = [c for c in t["candidates"] if c["fuel_kg"] is not None]
    best = min(ok, key=lambda c: c["fuel_kg"])
    assert t["options"] == best["options"] and t["tune_fuel_kg"] == best["fuel_kg"]
    assert t["tune_fuel_kg"] <= t["defaults_fuel_kg"]


def test_tuning_on_every_judged_duty_is_refused(tmp_path):
    """Judging on the tuning duties would report figures the tuning has seen: one line, exit 2."""
    duty = "cases/duties/duty6.toml"
    r = subprocess.run([sys.executable, "-m", "ems", "compare", "--duty", duty, "--tune-on", str(ROOT / duty),
                        "--strategies", "battery-preferred", "--out", str(tmp_path / "o")],
                       cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 2, r.stderr
    assert r.stderr.strip().count("\n") == 0 and "--tune-on" in r.stderr


def test_every_mpc_level_has_a_small_grid_of_valid_distinct_candidates(hybrid744):
    """The defaults first, then a few candidates, each within the MPC's own ranges and each changing a
    default (a candidate equal to the defaults would be a wasted MPC run of every tuning duty)."""
    import dataclasses

    from ems.mpc.controller import MpcOptions
    from ems.registry import check_options, names
    defaults = MpcOptions()
    for s in names("mpc"):
        cands = grid(s, hybrid744)
        assert cands[0] == {} and 3 <= len(cands) <= 5, s
        assert len({tuple(sorted(c.items())) for c in cands}) == len(cands), s
        for c in cands[1:]:
            assert check_options(s, c, hybrid744) == c
            assert dataclasses.replace(defaults, **c) != defaults, (s, c)

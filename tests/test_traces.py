"""A measured-looking trace made from a simulated run (``sim.cases.traces``): what it keeps of the run, what it
adds, and that the simulator reads and drives it."""
import numpy as np
import pytest

from ems.registry import make_controller
from sim.cases.duties import load_duty
from sim.cases.traces import sampled, trace_from_run, write_trace
from sim.simulator import simulate
from tests.conftest import write_duty

DUTY = """[track]
grade = [[0.0, 0.0]]
speed_limit = [[0.0, 25.0]]
[start]
dwell_s = 30
[[move]]
to_m = 800.0
hauled_t = 0
wagons = 0
dwell_s = 120
[[move]]
to_m = 0.0
hauled_t = 300
wagons = 6
dwell_s = 60
"""


@pytest.fixture(scope="module")
def run(hybrid744, tmp_path_factory):
    duty = write_duty(tmp_path_factory.mktemp("trace_src"), DUTY, "src")
    return simulate(hybrid744, duty, make_controller("battery-preferred", hybrid744))


def test_trace_keeps_the_run_and_adds_noise_pauses_and_mass_errors(run):
    """Without noise, pauses or mass spread the trace is the run sampled every second; with them: the speed
    within the noise's bound of the run's where it moves and exactly zero where it stands, the pauses
    lengthen it by their durations, and each movement's mass is off by at most the spread."""
    t, v, grade, mass, radius = sampled(run)
    assert t[-1] <= run.summary()["duration_s"] and np.all(np.diff(t) == 1.0)
    plain = trace_from_run(run, noise_kmh=0.0, mass_spread=0.0)
    # 0.05 km/h: a moving sample stays moving
    assert np.allclose(plain[1], np.where(v > 0.0, np.maximum(v, 0.05), 0.0))
    noisy = trace_from_run(run, seed=1, noise_kmh=0.4, mass_spread=0.05)
    assert np.all(np.abs(noisy[1] - plain[1])[v > 0.0] <= 0.4 + 0.05) and np.all(noisy[1][v == 0.0] == 0.0)
    moving = mass > 0.0
    assert np.all(np.abs(noisy[3][moving] / mass[moving] - 1.0) <= 0.05 + 1e-12)
    assert np.count_nonzero(np.diff(noisy[3])) == np.count_nonzero(np.diff(mass))   # the run's mass changes, no more
    paused = trace_from_run(run, pauses=((60.0, 100.0), (400.0, 50.0)))
    assert len(paused[0]) == len(t) + 150 and np.count_nonzero(paused[1] == 0.0) == np.count_nonzero(v == 0.0) + 150


def test_the_simulator_drives_the_trace(run, hybrid744, tmp_path):
    """The CSV loads as a speed trace and battery-preferred follows it to its end without losing time."""
    path = write_trace(tmp_path / "trace.csv", trace_from_run(run, seed=2, pauses=((100.0, 60.0),)))
    duty = load_duty(path)
    assert duty.arrays.kind != 0
    s = simulate(hybrid744, duty, make_controller("battery-preferred", hybrid744)).summary()
    assert s["completed"] and s["time_lost_s"] == 0.0
    assert s["duration_s"] == pytest.approx(duty.arrays.trace_t_s[-1], abs=1.0)   # the trace's last sample

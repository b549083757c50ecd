"""A shift of repeated duties (``sim.cases.shift``) and a long run's memory: it grows with the logged steps only."""
import subprocess
import sys
import tracemalloc

import numpy as np
import pytest

from ems.registry import make_controller
from sim.cases.duties import load_duty
from sim.simulator import simulate
from tests.conftest import CASES, ROOT

DUTY5 = CASES / "duties" / "duty5.toml"


def test_a_repeated_duty_returns_to_the_start_between_rounds():
    one = load_duty(DUTY5)
    two = load_duty(DUTY5, repeat=2)
    a, b = one.arrays, two.arrays
    assert two.name == "duty5x2" and two.n_moves == 2 * one.n_moves + 1  # the rounds and one return move
    back = one.n_moves  # the return move: from the last stop (1900 m in duty5.toml) to the start (100 m), light
    assert b.move_x_start_m[back] == pytest.approx(1900.0) and b.move_x_start_m[back + 1] == pytest.approx(100.0)
    assert b.move_wagon_kg[back] == 0.0 and b.move_dwell_s[back] == a.start_dwell_s
    back_m = b.move_x_start_m[back] - b.move_x_start_m[back + 1]
    assert b.move_s_end_m[-1] == pytest.approx(2 * a.move_s_end_m[-1] + back_m)  # path length: rounds + return
    np.testing.assert_array_equal(b.move_dwell_s[back + 1:], a.move_dwell_s)  # the second round as the first


def test_a_duty_that_ends_at_its_start_needs_no_return_move(tmp_path):
    p = tmp_path / "loop.toml"
    p.write_text('name = "loop"\n[track]\ngrade = [[0.0, 0.0]]\nspeed_limit = [[0.0, 20.0]]\n'
                 '[start]\nposition_m = 0.0\ndwell_s = 60\n[[move]]\nto_m = 500.0\ndwell_s = 30\n'
                 '[[move]]\nto_m = 0.0\ndwell_s = 10\n')
    d = load_duty(p, repeat=3).arrays
    assert len(d.move_s_end_m) == 6
    np.testing.assert_array_equal(d.move_dwell_s, [30.0, 70.0, 30.0, 70.0, 30.0, 10.0])  # + the start dwell


@pytest.mark.parametrize("bad", [0, 2.5, -1])
def test_a_duty_is_repeated_a_whole_number_of_times(bad):
    with pytest.raises(ValueError, match="whole number"):
        load_duty(DUTY5, repeat=bad)


def test_memory_grows_with_the_logged_steps_only(hybrid744):
    """Three rounds of duty 5 (about 170 000 steps): the peak memory of a run is its log and the log
    buffer's headroom (the simulator sizes it for 1.3 times the ideal duration plus 30 minutes, so at most
    1.6 times the rows kept, plus 1 MB for everything else), whatever the logging stride."""
    duty = load_duty(DUTY5, repeat=3)
    simulate(hybrid744, duty, make_controller("battery-preferred", hybrid744), log_every=100)  # compile
    peaks = {}
    for every in (1, 10, 100):
        tracemalloc.start()
        r = simulate(hybrid744, duty, make_controller("battery-preferred", hybrid744), log_every=every)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        assert r.completed and r.steps > 160_000
        assert len(r.data) == pytest.approx(r.steps / every, abs=2)  # every N-th step, and the last one
        assert peak <= 1.6 * r.data.nbytes + 1e6, every
        peaks[every] = peak
        del r
    assert peaks[100] < 1e6 and peaks[1] > 50 * peaks[100]  # a hundredth of the rows: a hundredth of the memory


def test_a_speed_trace_cannot_be_repeated_from_the_command_line():
    p = subprocess.run([sys.executable, "-m", "ems.cli", "simulate", "--duty", "cases/duties/trace_example.csv",
                        "--repeat", "2"], capture_output=True, text=True, cwd=ROOT)
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "--repeat:" in p.stderr

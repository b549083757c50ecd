"""The compiled-code cache: in the project's folder, without touching numba's process-wide configuration."""
import json
import os
import subprocess
import sys
import textwrap

from conftest import ROOT

SCRIPT = textwrap.dedent("""
    import json, sys
    import numba
    before = numba.config.CACHE_DIR
    import sim, sim.simulator, ems.cli, ems.optimal.nlp       # every module with compiled code
    after = numba.config.CACHE_DIR
    from sim import xp_numba
    from sim.numba_cache import cache_dir
    xp_numba.clip(3.0, 0.0, 2.0)                              # compiles and writes the cache

    @numba.njit(cache=True)
    def other(x):                                             # someone else's function in the same process
        return x + 1.0
    other(1.0)
    print(json.dumps({"before": before, "after": after, "cache_dir": str(cache_dir()),
                      "clip_path": xp_numba.clip.stats.cache_path, "other_path": other.stats.cache_path}))
""")


def _run(tmp_path):
    (tmp_path / "work").mkdir()
    script = tmp_path / "work" / "probe.py"
    script.write_text(SCRIPT)
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env.update(HYBRID_SHUNTER_CACHE=str(tmp_path / "cache"), PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, str(script)], cwd=tmp_path / "work", env=env, check=True,
                         capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_cache_in_project_folder_and_numba_config_untouched(tmp_path):
    r = _run(tmp_path)
    assert r["after"] == r["before"] == ""                    # importing the project sets no numba config
    cache = tmp_path / "cache"
    assert r["cache_dir"].startswith(str(cache / "numba-"))
    assert r["clip_path"].startswith(r["cache_dir"])
    assert list(cache.rglob("xp_numba.clip-*.nbi")) and list(cache.rglob("xp_numba.clip-*.nbc"))
    # a function outside sim/ and ems/ keeps numba's default place (its own __pycache__), not ours
    assert not r["other_path"].startswith(str(cache))
    assert not list(cache.rglob("probe.other-*"))

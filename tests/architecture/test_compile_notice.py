"""The first compile of the package's numba code in a process says so on stderr, once; a process that
loads the same code from the cache prints nothing (chatter_gym.numba_cache.announce_compiles)."""

import os
import subprocess
import sys
from pathlib import Path

from chatter_gym import numba_cache

ROOT = Path(__file__).resolve().parents[2]
# a small kernel function (a compile of a fraction of a second), reached as a first env step reaches the kernel
CODE = ("import chatter_gym.sim.batch\n"
        "from chatter_gym.sim._kernel.events import _hermite\n"
        "_hermite(1.0, 2.0, 3.0, 4.0, 0.5)\n_hermite(1.0, 2.0, 3.0, 4.0, 0.25)\nprint('done')")


def _run(cache_dir):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir), PYTHONPATH=str(ROOT))
    p = subprocess.run([sys.executable, "-c", CODE], cwd=ROOT, env=env, capture_output=True, text=True, check=True)
    return p.stdout, p.stderr


def test_a_first_compile_prints_one_line_to_stderr_and_a_cached_run_none(tmp_path):
    out, err = _run(tmp_path)
    assert out.strip() == "done"  # nothing on stdout
    lines = [ln for ln in err.splitlines() if "compiling" in ln]
    assert lines == [f"chatter-gym: compiling the simulator, once, about {numba_cache.COMPILE_SECONDS['chatter_gym']} s "
                     "of CPU (cached for every later run)"]
    _, err = _run(tmp_path)
    assert "compiling" not in err


def test_the_notice_names_its_part_once_per_process(monkeypatch):
    monkeypatch.setattr(numba_cache, "_announced", set())
    assert numba_cache._compile_notice("numpy.linalg") is None
    assert "the orbit code" in numba_cache._compile_notice("chatter_gym.orbits._compiled.shooting")
    assert numba_cache._compile_notice("chatter_gym.orbits._relay") is None
    assert "the simulator" in numba_cache._compile_notice("chatter_gym.sim._kernel.driver")
    assert numba_cache._compile_notice("chatter_gym.sim._kernel.field") is None

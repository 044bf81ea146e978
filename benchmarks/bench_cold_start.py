"""Cold start (not a test): what a new user pays before the first answer, from empty caches.

For each call below, a fresh copy of the tree's tracked files (what ``git clone`` gives: no
``__pycache__``, so no numba cache either; ``NUMBA_CACHE_DIR`` also points at an empty directory)
runs the call once in a new process (cold), then again in another new process (warm: the caches
the first run wrote). Each figure is the child process's CPU seconds (user + system) and its wall
seconds.

* ``import chatter_gym``; ``chatter-gym --help`` and an argument error (``simulate --mu x``), what
  every console call pays before it does anything;
* the first ``gym.make("Chattering-v0")`` + ``reset`` + ``step``;
* the first ``chatter-gym simulate`` (the README's first example), and the same on a general loop
  of 4 states (the kernel's generic path);
* the first super-twisting ``chatter-gym orbit`` (docs/orbits.md's first example), and the same with
  ``--method compiled`` (the whole shooting in one numba call over the kernel).

    python benchmarks/bench_cold_start.py [TREE] [--only NAME,...] [--json FILE]

TREE defaults to the checkout this file is in. On a shared machine, read the CPU seconds: the
wall seconds include the time other processes held the cores.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CALLS = {
    "import": "import chatter_gym",
    # what every console call pays before it does anything (the console script calls this main)
    "--help": "from chatter_gym.cli import main\nmain(['--help'])",
    "bad argument": ("from chatter_gym.cli import main\n"
                     "try:\n    main(['simulate', '--mu', 'x'])\nexcept SystemExit as e:\n    assert e.code == 2, e.code"),
    "env step": ("import gymnasium as gym, chatter_gym\n"
                 "env = gym.make('Chattering-v0'); env.reset(seed=0); env.action_space.seed(0)\n"
                 "env.step(env.action_space.sample())"),
    "simulate": ("from chatter_gym.cli import main\n"
                 "main(['simulate', '--controller', 'fosmc', '--M', '66', '--mu', '0.2', '--json'])"),
    # a general loop (4 states: the paper's plant 1/s behind 1/(0.01 s + 1)^3) runs the generic path
    "simulate (4 states)": ("from chatter_gym.cli import main\n"
                            "main(['simulate', '--k1', '6.726', '--k2', '11', '--plant-num', '1', '--plant-den', '1 0', "
                            "'--actuator-den', '1e-6 3e-4 0.03 1', '--json'])"),
    "orbit (STA)": ("from chatter_gym.cli import main\n"
                    "main(['orbit', '--mu', '0.01', '--k1', '6.726', '--k2', '11', '--json'])"),
    "orbit compiled": ("from chatter_gym.cli import main\n"
                       "main(['orbit', '--mu', '0.01', '--k1', '6.726', '--k2', '11', '--method', 'compiled', '--json'])"),
}


def fresh_copy(tree: Path, dest: Path) -> Path:
    """The tracked files of ``tree`` (its working-tree contents) under ``dest``: a clone without caches."""
    files = subprocess.run(["git", "ls-files", "-z"], cwd=tree, capture_output=True, check=True).stdout
    for name in filter(None, files.decode().split("\0")):
        src = tree / name
        if src.is_file():
            out = dest / name
            out.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, out)
    return dest


def timed(code: str, cwd: Path, cache_dir: Path) -> tuple[float, float, str]:
    """(CPU s, wall s, stderr) of ``python -c code`` in a new process."""
    env = dict(os.environ, PYTHONPATH=str(cwd), NUMBA_CACHE_DIR=str(cache_dir), OMP_NUM_THREADS="1")
    env.pop("NUMBA_DISABLE_JIT", None)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    p = subprocess.run([sys.executable, "-c", code], cwd=cwd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if p.returncode:
        sys.exit(f"{code!r} failed:\n{p.stderr[-3000:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return cpu, wall, p.stderr


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("tree", nargs="?", default=str(Path(__file__).resolve().parents[1]))
    ap.add_argument("--only", default=None, help="comma-separated subset of: " + ", ".join(CALLS))
    ap.add_argument("--json", default=None, help="also write the figures to this file")
    a = ap.parse_args(argv)
    tree = Path(a.tree).resolve()
    names = a.only.split(",") if a.only else list(CALLS)
    rows = {}
    print(f"cold start of {tree} (CPU s / wall s; cold: empty caches, warm: the same call again)", flush=True)
    for name in names:
        with tempfile.TemporaryDirectory(prefix="chatter-cold-") as tmp:
            clone = fresh_copy(tree, Path(tmp) / "clone")
            cache = Path(tmp) / "numba-cache"
            cache.mkdir()
            cold_cpu, cold_wall, err = timed(CALLS[name], clone, cache)
            warm_cpu, warm_wall, _ = timed(CALLS[name], clone, cache)
        notice = [ln for ln in err.splitlines() if "compiling" in ln]
        rows[name] = {"cold_cpu": cold_cpu, "cold_wall": cold_wall, "warm_cpu": warm_cpu, "warm_wall": warm_wall,
                      "notice": notice}
        print(f"{name:14s} cold {cold_cpu:7.1f} CPU s {cold_wall:7.1f} wall s | warm {warm_cpu:6.2f} CPU s "
              f"{warm_wall:6.2f} wall s" + (f" | stderr: {notice[0]}" if notice else ""), flush=True)
    if a.json:
        Path(a.json).write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()

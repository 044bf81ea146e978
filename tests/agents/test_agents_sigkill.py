"""Fault test: a training run SIGKILLed at random moments, 5 times, leaves a directory
that ``--resume`` continues and that ``compare`` refuses or scores correctly, never a mixed one."""

import multiprocessing
import os
import random
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("stable_baselines3")

from agents.compare import compare  # noqa: E402
from agents.rundir import RunDirError, check_run, saved_timesteps  # noqa: E402
from chatter_gym.cli import main  # noqa: E402

TIMESTEPS = 2048
TRAIN = ["--preset", "tiny", "--timesteps", str(TIMESTEPS), "--n-envs", "2", "--no-progress", "--hyperparams",
         "n_steps:32", "batch_size:32", "n_epochs:1", "checkpoint_freq:64", "eval_freq:128"]
COND = [{"mu": 0.01, "alpha": 1.0, "Omega": 10.0}]


def _argv(out: Path) -> list[str]:
    resume = ["--resume", str(out)] if (out / "config.yml").exists() else []
    return ["train", *TRAIN, *resume, "--out", str(out)]


def _child(argv):
    os._exit(main(argv))


def _start(out: Path):
    # fork: the child starts training at once (torch, SB3 and the kernels are already imported here)
    proc = multiprocessing.get_context("fork").Process(target=_child, args=(_argv(out),))
    proc.start()
    return proc


def _checkpoints(out: Path) -> int:
    return len(list((out / "checkpoints").glob("*.zip")))


def _assert_not_mixed(out: Path) -> None:
    """Every file is complete, and the directory is one run: complete, or refused as incomplete."""
    if not out.exists():
        return
    for p in (out / "checkpoints").glob("*.zip"):
        assert saved_timesteps(p) is not None, f"broken checkpoint {p.name}"
    if (out / "eval" / "evaluations.npz").exists():
        ts = np.load(out / "eval" / "evaluations.npz")["timesteps"]
        assert np.all(np.diff(ts) > 0), f"evaluation history out of order: {ts}"
    if (out / "config.yml").exists():
        assert yaml.safe_load((out / "config.yml").read_text())["timesteps"] == TIMESTEPS
    try:
        cfg = check_run(out)
    except RunDirError as e:
        assert "incomplete" in str(e) or "no saved model" in str(e) or "not a training run" in str(e)
    else:
        assert saved_timesteps(out / "model.zip") >= cfg["timesteps"]


def _compile_first(tmp_path: Path) -> None:
    """One short run of the same recipe, checkpoints and evaluation included, to its end: it leaves
    every kernel path the children take in numba's disk cache. From an empty cache a child otherwise
    compiles the evaluation's path after its first checkpoints, and the kill lands inside that
    compile, again in every attempt (223 s for this test from an empty cache, 19 s warm). Forked like the
    children: this process must not run the training itself, since a fork after torch's threads
    started can deadlock the child."""
    warm = ["train", *TRAIN, "--timesteps", "256", "--out", str(tmp_path / "warm")]
    proc = multiprocessing.get_context("fork").Process(target=_child, args=(warm,))
    proc.start()
    proc.join(timeout=600)
    assert proc.exitcode == 0


def test_sigkill_at_random_moments_then_resume_and_compare(tmp_path):
    _compile_first(tmp_path)
    out = tmp_path / "run"
    rng = random.Random(20261215)
    kills = 0
    for _ in range(5):
        before = _checkpoints(out)
        proc = _start(out)
        deadline = time.monotonic() + 120
        # a random moment, by progress rather than by the clock (a warm env runs ~30 checkpoints a
        # second, so a delay in seconds let most attempts finish): after 1-3 new checkpoints, then
        # within a checkpoint's time, in a rollout, an update or a write
        target = before + rng.randint(1, 3)
        while proc.is_alive() and _checkpoints(out) < target and time.monotonic() < deadline:
            time.sleep(0.002)
        time.sleep(rng.uniform(0.0, 0.03))
        if proc.is_alive():
            proc.kill()  # SIGKILL: no handler, no cleanup
            kills += 1
        proc.join(timeout=60)
        _assert_not_mixed(out)
    assert main(_argv(out)) == 0  # resume to the end
    assert kills >= 3  # most attempts were killed mid-run, not finished first
    _assert_not_mixed(out)
    cfg = check_run(out)
    ts = np.load(out / "eval" / "evaluations.npz")["timesteps"]
    assert list(ts) == list(range(128, TIMESTEPS + 1, 128))  # history complete across every resume
    assert not list(out.rglob("*.tmp"))
    # without the oracle and its table: their searches (~3 of this test's ~4.5 min from the empty
    # oracle cache of a fresh clone) are not what it is about; tests/baselines/test_baselines_table.py
    # tests the table, studies/learned_schedules/test_oracle_table.py the study's
    report = compare(out, conditions=COND, oracle=False, table=False, plot=False, out_dir=tmp_path / "cmp")
    (row,) = report["conditions"]
    assert np.isfinite(row["policies"]["learned"]["reward"]) and report["env_kwargs"] == cfg["env_kwargs"]

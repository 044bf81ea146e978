r"""Several training seeds at once (``chatter-gym train --seeds 0 1 2 [--backend ray]``).

One task per seed on the :mod:`chatter_gym.execution` backend, each single-threaded (torch and
numba on one thread, as a single ``train`` is). A task trains into a temporary directory on its
worker and returns every file it wrote (``model.zip``, ``config.yml``, ``eval/``, checkpoints) as
bytes; the driver writes them to ``OUT/seed_<s>/``, so workers need no disk shared with the
driver. Training is a pure function of its arguments and seed: the same seed gives the same
parameters on either backend (``tests``).
"""

from __future__ import annotations

import tempfile
from collections.abc import Sequence
from pathlib import Path

import yaml

__all__ = ["train_seeds", "train_seed_task"]


def seed_dir(out_dir: str | Path, seed: int) -> Path:
    return Path(out_dir) / f"seed_{int(seed)}"


def train_seed_task(kwargs: dict) -> dict[str, bytes]:
    """Train with ``kwargs`` (:func:`agents.training.train`) in a temporary directory and return
    its files by relative path."""
    from .training import train

    with tempfile.TemporaryDirectory(prefix="chatter-gym-train-") as tmp:
        train(**{**kwargs, "out_dir": tmp, "progress_bar": False})
        root = Path(tmp)
        return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def _write(files: dict[str, bytes], out: Path) -> None:
    for rel, data in files.items():
        path = out / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)
    args = out / "args.yml"
    if args.exists():  # record where the run lives, not the worker's temporary directory
        a = yaml.safe_load(args.read_text())
        a["out_dir"] = str(out)
        args.write_text(yaml.safe_dump(a, sort_keys=False))


def train_seeds(seeds: Sequence[int], *, out_dir: str | Path = "runs/ppo", executor=None, backend: str = "local",
                n_jobs: int = 1, address: str | None = None, **train_kwargs) -> list[Path]:
    """Train one run per seed (module docstring); returns ``OUT/seed_<s>/model.zip`` in seed order.

    ``train_kwargs`` are :func:`agents.training.train`'s (``seed``, ``out_dir`` and
    ``progress_bar`` are set here). ``executor``: an open executor (left open), else one is made
    from ``backend``, ``n_jobs`` (at most one per seed) and ``address``.
    """
    from chatter_gym.execution import make_executor

    seeds = [int(s) for s in seeds]
    if not seeds or len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds must be distinct integers (at least one), got {list(seeds)!r}")
    bad = {"seed", "out_dir", "progress_bar"} & set(train_kwargs)
    if bad:
        raise ValueError(f"train_seeds sets {sorted(bad)} itself")
    ex = executor or make_executor(backend, n_jobs=min(int(n_jobs), len(seeds)), address=address)
    try:
        tasks = [({**train_kwargs, "seed": s},) for s in seeds]
        for i, files in ex.imap_unordered(train_seed_task, tasks):
            _write(files, seed_dir(out_dir, seeds[i]))  # as each seed finishes: a crash keeps the others
    finally:
        if executor is None:
            ex.close()
    return [seed_dir(out_dir, s) / "model.zip" for s in seeds]

r"""Several trained models (seeds) compared at once: mean and confidence interval over runs.

Input: the reports of :func:`agents.compare.compare` for models trained with the same
configuration but different seeds, all evaluated on the same conditions with the same episode
seed. The baselines (and the oracle) do not depend on the model, so their per-condition rewards
are one vector, the same in every report (checked). The learned rewards form a score matrix
``R`` of shape (runs, conditions).

Each summary metric of :mod:`agents.compare` is computed on ``R`` (the fractions over all
entries, the median improvement and the oracle share on the per-condition mean over runs; on a
single run each is that run's own summary value); we report it with a 95% confidence interval
from rliable's *stratified bootstrap* (:func:`stratified_bootstrap_ci`: runs resampled with replacement independently within each
condition; Agarwal et al. 2021, "Deep RL at the edge of the statistical precipice"), plus the
interquartile mean (IQM, ``rliable.metrics.aggregate_iqm``) of all learned rewards, rliable's
recommended aggregate. With few runs (3-5) the interval is wide, which is the point of showing it.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np

__all__ = ["stratified_bootstrap_ci", "aggregate_reports", "write_aggregate"]

_HB = ("sta_hb_amplitude", "sta_hb_power")


def stratified_bootstrap_ci(scores: np.ndarray, statistic: Callable[[np.ndarray], float], *, reps: int = 2000,
                            confidence: float = 0.95, seed: int = 0) -> tuple[float, float, float]:
    """``(point, low, high)`` of ``statistic`` of a (runs, tasks) score matrix: the point estimate
    on ``scores`` and the stratified-bootstrap percentile interval over ``reps`` resamples.

    The algorithm of rliable's ``StratifiedBootstrap`` (``task_bootstrap=False``) with its
    percentile interval: each resample draws, for every task (column) independently, as many runs
    as there are, with replacement. Written out here because ``rliable.library`` does not run on
    the current stack: rliable 1.2 hands ``random_state`` to ``arch.bootstrap``, which arch >= 6
    rejects, and arch < 8 does not import with pandas 3 (``rliable.metrics`` is used as is).
    Deterministic for a given ``seed``.
    """
    m = np.asarray(scores, dtype=float)
    if m.ndim != 2 or m.shape[0] < 1 or m.shape[1] < 1:
        raise ValueError(f"scores must be a (runs, tasks) matrix, got shape {m.shape}")
    if isinstance(reps, bool) or not isinstance(reps, int) or reps < 1:
        raise ValueError(f"reps must be an integer >= 1, got {reps!r}")
    if not 0 < confidence < 1:
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
    rng = np.random.default_rng(seed)
    n, t = m.shape
    cols = np.arange(t)
    boot = np.array([statistic(m[rng.integers(0, n, size=(n, t)), cols]) for _ in range(reps)])
    tail = 100 * (1 - confidence) / 2
    low, high = np.percentile(boot, [tail, 100 - tail])
    return float(statistic(m)), float(low), float(high)


def _metrics(base: Mapping[str, np.ndarray]) -> dict[str, Callable[[np.ndarray], float]]:
    """Summary metrics of :mod:`agents.compare` as functions of a (runs, conditions) reward matrix;
    on one run (a 1-row matrix) each is exactly that run's summary value."""
    hb = np.maximum(base[_HB[0]], base[_HB[1]])
    out = {"mean_reward": lambda m: float(np.mean(m)),
           "fraction_at_least_hb": lambda m: float(np.mean(m - hb >= 0)),
           "median_improvement_over_hb": lambda m: float(np.median(m.mean(axis=0) - hb))}
    if "mu_star_rule" in base:
        out["fraction_at_least_mu_star_rule"] = lambda m: float(np.mean(m >= base["mu_star_rule"]))
    if "oracle" in base:
        head = base["oracle"] - hb
        above = head > 0
        if above.any():
            out["oracle_share"] = lambda m: float((m.mean(axis=0) - hb)[above].sum() / head[above].sum())
    return out


def _matrices(reports: Sequence[Mapping]) -> tuple[np.ndarray, dict[str, np.ndarray], list]:
    keys = [(r["mu"], r["alpha"], r["Omega"]) for r in reports[0]["conditions"]]
    learned, base = [], None
    for rep in reports:
        if [(r["mu"], r["alpha"], r["Omega"]) for r in rep["conditions"]] != keys:
            raise ValueError(f"reports: {rep['model']} was evaluated on other conditions than {reports[0]['model']}")
        pol = [r["policies"] for r in rep["conditions"]]
        learned.append([p["learned"]["reward"] for p in pol])
        b = {n: np.array([p[n]["reward"] for p in pol]) for n in pol[0] if n != "learned"}
        if base is None:
            base = b
        elif set(b) != set(base) or any(not np.array_equal(b[n], base[n]) for n in b):
            raise ValueError(f"reports: the baselines of {rep['model']} differ from those of {reports[0]['model']} "
                             "(different env arguments or evaluation seed): runs are not comparable")
    return np.array(learned, dtype=float), base, keys


def aggregate_reports(reports: Sequence[Mapping], *, reps: int = 2000, confidence: float = 0.95,
                      seed: int = 0) -> dict:
    """Mean and CI over runs of every metric (module docstring), and each run's own values."""
    if len(reports) < 2:
        raise ValueError(f"reports: need at least 2 runs to aggregate, got {len(reports)}")
    from rliable import metrics as rm

    R, base, keys = _matrices(reports)
    if not all(h in base for h in _HB):
        raise ValueError(f"reports: need the baselines {list(_HB)} to measure against HB")
    stats = {}
    for name, fn in _metrics(base).items():
        point, lo, hi = stratified_bootstrap_ci(R, fn, reps=reps, confidence=confidence, seed=seed)
        stats[name] = {"mean": point, "ci_low": lo, "ci_high": hi, "per_run": [fn(row[None]) for row in R]}
    point, lo, hi = stratified_bootstrap_ci(R, rm.aggregate_iqm, reps=reps, confidence=confidence, seed=seed)
    stats["iqm_reward"] = {"mean": point, "ci_low": lo, "ci_high": hi, "per_run": [float(rm.aggregate_iqm(row[None]))
                                                                                   for row in R]}
    return {"models": [str(r["model"]) for r in reports], "n_runs": len(reports), "n_conditions": len(keys),
            "confidence": confidence, "reps": reps,
            "method": "stratified bootstrap over runs within each condition (rliable's), percentile interval",
            "metrics": stats, "baseline_mean_reward": {n: float(v.mean()) for n, v in base.items()},
            "markdown": _markdown(reports, stats, base, confidence)}


def _markdown(reports, stats, base, confidence) -> str:
    lines = [f"# {len(reports)} runs on {len(reports[0]['conditions'])} held-out conditions",
             "", f"Over runs and {confidence:.0%} CI (stratified bootstrap over runs within each "
             "condition, as rliable's).", "", "| metric | over runs | CI | per run |", "|---|---|---|---|"]
    for name, s in stats.items():
        lines.append(f"| {name} | {s['mean']:+.3f} | [{s['ci_low']:+.3f}, {s['ci_high']:+.3f}] | "
                     + ", ".join(f"{v:+.3f}" for v in s["per_run"]) + " |")
    lines += ["", "Baselines (same for every run), mean reward per step: "
              + ", ".join(f"{n} {v.mean():+.3f}" for n, v in base.items()), "",
              "Runs: " + ", ".join(str(r["model"]) for r in reports)]
    return "\n".join(lines) + "\n"


def write_aggregate(agg: Mapping, out_dir: str | Path) -> dict[str, Path]:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"json": out / "aggregate.json", "markdown": out / "aggregate.md"}
    paths["json"].write_text(json.dumps({k: v for k, v in agg.items() if k != "markdown"}, indent=1, default=float))
    paths["markdown"].write_text(agg["markdown"])
    return paths

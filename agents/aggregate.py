r"""Several trained models (seeds) compared at once: mean and confidence interval over runs.

Input: the reports of :func:`agents.compare.compare` for models trained with the same
configuration but different seeds, all evaluated on the same conditions with the same episode
seed. The baselines (and the oracle) do not depend on the model, so their per-condition rewards
are one vector, the same in every report (checked). The learned rewards form a score matrix
``R`` of shape (runs, conditions).

Each summary metric of :mod:`agents.compare` is a function of one row of ``R``; over runs we
report its mean and a 95% confidence interval from rliable's *stratified bootstrap*
(:func:`stratified_bootstrap_ci`: runs resampled with replacement independently within each
condition, Agarwal et al. 2021), plus the interquartile mean (IQM) of all learned rewards, rliable's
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
    on ``scores`` and rliable's stratified-bootstrap percentile interval (``reps`` resamples)."""
    from rliable import library as rly

    m = np.asarray(scores, dtype=float)
    if m.ndim != 2 or m.shape[0] < 1 or m.shape[1] < 1:
        raise ValueError(f"scores must be a (runs, tasks) matrix, got shape {m.shape}")
    point, ci = rly.get_interval_estimates({"x": m}, lambda x: np.array([statistic(x)]), reps=int(reps),
                                           confidence_interval_size=float(confidence),
                                           random_state=np.random.RandomState(seed))
    return float(point["x"][0]), float(ci["x"][0, 0]), float(ci["x"][1, 0])


def _per_run(fn: Callable[[np.ndarray], float]) -> Callable[[np.ndarray], float]:
    return lambda m: float(np.mean([fn(row) for row in m]))


def _metrics(base: Mapping[str, np.ndarray]) -> dict[str, Callable[[np.ndarray], float]]:
    """Summary metrics of :mod:`agents.compare` as functions of one run's learned rewards."""
    hb = np.maximum(base[_HB[0]], base[_HB[1]])
    out = {"mean_reward": np.mean,
           "fraction_at_least_hb": lambda r: float(np.mean(r - hb >= 0)),
           "median_improvement_over_hb": lambda r: float(np.median(r - hb))}
    if "mu_star_rule" in base:
        out["fraction_at_least_mu_star_rule"] = lambda r: float(np.mean(r >= base["mu_star_rule"]))
    if "oracle" in base:
        head = base["oracle"] - hb
        above = head > 0
        if above.any():
            out["oracle_share"] = lambda r: float((r - hb)[above].sum() / head[above].sum())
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
        point, lo, hi = stratified_bootstrap_ci(R, _per_run(fn), reps=reps, confidence=confidence, seed=seed)
        stats[name] = {"mean": point, "ci_low": lo, "ci_high": hi, "per_run": [float(fn(row)) for row in R]}
    point, lo, hi = stratified_bootstrap_ci(R, rm.aggregate_iqm, reps=reps, confidence=confidence, seed=seed)
    stats["iqm_reward"] = {"mean": point, "ci_low": lo, "ci_high": hi, "per_run": [float(rm.aggregate_iqm(row[None]))
                                                                                   for row in R]}
    return {"models": [str(r["model"]) for r in reports], "n_runs": len(reports), "n_conditions": len(keys),
            "confidence": confidence, "reps": reps, "method": "rliable stratified bootstrap (percentile)",
            "metrics": stats, "baseline_mean_reward": {n: float(v.mean()) for n, v in base.items()},
            "markdown": _markdown(reports, stats, base, confidence)}


def _markdown(reports, stats, base, confidence) -> str:
    lines = [f"# {len(reports)} runs on {len(reports[0]['conditions'])} held-out conditions",
             "", f"Mean over runs and {confidence:.0%} CI (rliable stratified bootstrap over runs within each "
             "condition).", "", "| metric | mean | CI | per run |", "|---|---|---|---|"]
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

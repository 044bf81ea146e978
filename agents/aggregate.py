r"""Several trained models (seeds) compared at once: mean and confidence interval over runs.

Input: the reports of :func:`agents.compare.compare` for models trained with the same
configuration but different seeds, all evaluated on the same conditions with the same episode
seed. The baselines (and the oracle) do not depend on the model, so their per-condition rewards
are one vector, the same in every report (checked). The learned rewards form a score matrix
``R`` of shape (runs, conditions).

Each summary metric is :func:`agents.compare.summarize`'s own, computed per run (row of ``R``)
and averaged over runs; we report it with a 95% confidence interval from rliable's *stratified
bootstrap* (:func:`stratified_bootstrap_ci`: runs resampled with replacement independently within
each condition; Agarwal et al. 2021, "Deep RL at the edge of the statistical precipice"), plus the
interquartile mean (IQM, ``rliable.metrics.aggregate_iqm``) of all learned rewards, rliable's
recommended aggregate. With few runs (3-5) the interval is wide, which is the point of showing it;
for a per-run median (``median_improvement_over_hb``) a resample mixes runs condition by
condition, so its percentile interval need not contain the point estimate (seen with 3 tiny runs).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np

from .provenance import other_note, platform_status, recorded_status

__all__ = ["aggregate_files", "aggregate_reports", "write_aggregate", "SUMMARY_KEYS", "stratified_bootstrap_ci",
           "physics_status", "physics_note"]

_HB = ("sta_hb_amplitude", "sta_hb_power")


def stratified_bootstrap_ci(scores: np.ndarray, statistic: Callable[[np.ndarray], object], *, reps: int = 2000,
                            confidence: float = 0.95, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(point, low, high)`` of ``statistic`` (a number or a vector) of a (runs, tasks) score
    matrix, each as a 1-d array: the value on ``scores`` and the stratified-bootstrap percentile
    interval over ``reps`` resamples.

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
    boot = np.array([np.atleast_1d(np.asarray(statistic(m[rng.integers(0, n, size=(n, t)), cols]), float))
                     for _ in range(reps)])
    tail = 100 * (1 - confidence) / 2
    # a statistic undefined on every resample (a key a setting does not have, e.g. hb_identify in A)
    # has no interval: NaN, without numpy's all-NaN warning
    low, high = np.full(boot.shape[1], np.nan), np.full(boot.shape[1], np.nan)
    some = ~np.all(np.isnan(boot), axis=0)
    if some.any():
        low[some], high[some] = np.nanpercentile(boot[:, some], [tail, 100 - tail], axis=0)
    return np.atleast_1d(np.asarray(statistic(m), float)), low, high


#: Keys of :func:`agents.compare.summarize` reported over runs (with ``mean_reward`` of the learned policy);
#: the comparison with the two reference rules first (:mod:`agents.rules`, tolerance 0.01).
SUMMARY_KEYS = ("fraction_at_least_mu_star_rule", "fraction_at_least_hb_reward_rule", "oracle_share_over_mu_star_rule",
                "oracle_share_over_hb_reward_rule", "fraction_at_least_model_based", "fraction_at_least_oracle_table",
                "fraction_at_least_hb_identify", "fraction_at_least_hb", "median_improvement_over_hb",
                "oracle_share", "oracle_share_median")
#: References of :func:`aggregate_files`'s probability of improvement (rliable), where present.
IMPROVEMENT_OVER = ("mu_star_rule", "hb_reward_rule", "hb_identify", "oracle_table")


def run_summary(learned: np.ndarray, base: Mapping[str, np.ndarray]) -> dict[str, float]:
    """One run's summary, by :func:`agents.compare.summarize` itself (one definition of every
    metric): ``mean_reward`` of the learned policy and :data:`SUMMARY_KEYS` (NaN where None)."""
    from .compare import summarize

    rows = [{"policies": {"learned": {"reward": float(v)}, **{n: {"reward": float(b[j])} for n, b in base.items()}}}
            for j, v in enumerate(learned)]
    s = summarize(rows)
    out = {"mean_reward": s["mean_reward"]["learned"]}
    out.update({k: math.nan if s.get(k) is None else float(s[k]) for k in SUMMARY_KEYS})
    return out


def _over_runs(base: Mapping[str, np.ndarray]) -> Callable[[np.ndarray], np.ndarray]:
    """Every metric as the mean over the runs (rows) of each run's summary."""
    return lambda m: np.array([list(run_summary(row, base).values()) for row in m]).mean(axis=0)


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
    per_run = [run_summary(row, base) for row in R]
    names = list(per_run[0])
    point, lo, hi = stratified_bootstrap_ci(R, _over_runs(base), reps=reps, confidence=confidence, seed=seed)
    stats = {n: {"mean": _num(point[i]), "ci_low": _num(lo[i]), "ci_high": _num(hi[i]),
                 "per_run": [_num(r[n]) for r in per_run]} for i, n in enumerate(names) if not math.isnan(point[i])}
    point, lo, hi = stratified_bootstrap_ci(R, rm.aggregate_iqm, reps=reps, confidence=confidence, seed=seed)
    stats["iqm_reward"] = {"mean": _num(point[0]), "ci_low": _num(lo[0]), "ci_high": _num(hi[0]),
                           "per_run": [float(rm.aggregate_iqm(row[None])) for row in R]}
    return {"models": [str(r["model"]) for r in reports], "n_runs": len(reports), "n_conditions": len(keys),
            "confidence": confidence, "reps": reps,
            "method": "stratified bootstrap over runs within each condition (rliable's), percentile interval",
            "metrics": stats, "baseline_mean_reward": {n: float(v.mean()) for n, v in base.items()},
            "markdown": _markdown(reports, stats, base, confidence)}


def _num(x) -> float | None:
    return None if x is None or not math.isfinite(float(x)) else float(x)


def _markdown(reports, stats, base, confidence) -> str:
    lines = [f"# {len(reports)} runs on {len(reports[0]['conditions'])} held-out conditions",
             "", f"Over runs and {confidence:.0%} CI (stratified bootstrap over runs within each "
             "condition, as rliable's).", "", "| metric | over runs | CI | per run |", "|---|---|---|---|"]
    for name, s in stats.items():
        lines.append(f"| {name} | {s['mean']:+.3f} | [{s['ci_low']:+.3f}, {s['ci_high']:+.3f}] | "
                     + ", ".join("-" if v is None else f"{v:+.3f}" for v in s["per_run"]) + " |")
    lines += ["", "Baselines (same for every run), mean reward per step: "
              + ", ".join(f"{n} {v.mean():+.3f}" for n, v in base.items()), "",
              "Runs: " + ", ".join(str(r["model"]) for r in reports)]
    return "\n".join(lines) + "\n"


def aggregate_files(paths: Sequence[str | Path], *, reps: int = 2000, seed: int = 0) -> dict:
    """:func:`aggregate_reports` of ``compare.json`` files, with rliable's probability of improvement
    of the learned schedule over each reference of :data:`IMPROVEMENT_OVER` (a deterministic rule's
    runs are copies of its one score per condition) and the learned rewards per condition."""
    from rliable import metrics as rm

    reports = [json.loads(Path(p).read_text()) for p in paths]
    for rep, p in zip(reports, paths):
        rep.setdefault("model", str(p))
    agg = aggregate_reports(reports, reps=reps, seed=seed)
    R, base, _ = _matrices(reports)
    agg["probability_of_improvement"] = {n: float(rm.probability_of_improvement(R, np.tile(base[n], (len(R), 1))))
                                         for n in IMPROVEMENT_OVER if n in base}
    agg["conditions"] = [{**{k: c[k] for k in ("mu", "alpha", "Omega") if k in c}, "set": c.get("set", ""),
                          "learned_mean": float(R[:, j].mean()), "learned_min": float(R[:, j].min()),
                          "learned_max": float(R[:, j].max()), **{n: float(v[j]) for n, v in base.items()}}
                         for j, c in enumerate(reports[0]["conditions"])]
    agg["physics"] = physics_status(reports)
    agg["platform"] = platform_status(reports)
    return agg


def physics_status(reports: Sequence[Mapping]) -> dict:
    """Which reports were scored by another simulator, env or HB code than this tree's (their
    ``physics`` fingerprint, :func:`baselines.oracle.physics_fingerprint`, differs: rescore them)
    and which do not record one (written before the fingerprint was)."""
    from baselines.oracle import physics_fingerprint

    return recorded_status(reports, "physics", physics_fingerprint())


def physics_note(status: Mapping) -> str | None:
    """A warning line for :func:`physics_status`'s ``other`` reports, or None."""
    return other_note(status, "by other physics code than this tree's",
                      "their numbers may not be today's; delete their compare*/ directories and rerun to rescore")


def write_aggregate(agg: Mapping, out_dir: str | Path) -> dict[str, Path]:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"json": out / "aggregate.json", "markdown": out / "aggregate.md"}
    paths["json"].write_text(json.dumps({k: v for k, v in agg.items() if k != "markdown"}, indent=1, default=float))
    paths["markdown"].write_text(agg["markdown"])
    return paths

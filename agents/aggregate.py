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

Per-cell verdicts (:func:`verdict_stats`, :mod:`agents.verdicts`): for each reference and both
rules at once, the fraction of cells the learned schedule is at least as good as, better than and
worse than, and the fraction undecided (a verdict that flips under a one-ulp probe,
:mod:`agents.ulp_probe`), each as the mean over runs with the same stratified-bootstrap CI over the
runs x cells 0/1 matrix. Under the ``"legacy"`` scoring (one episode) "at least as good" is the
summary's ``fraction_at_least_*``; under ``"paired"`` it rests on K episodes per cell.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np

from .provenance import other_note, platform_status, recorded_status
from .verdicts import check_resampling

__all__ = ["aggregate_files", "aggregate_reports", "write_aggregate", "SUMMARY_KEYS", "stratified_bootstrap_ci",
           "physics_status", "physics_note", "verdict_stats", "scoring_of"]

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
    check_resampling(reps, confidence)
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
                      seed: int = 0, probes: Sequence[Sequence[Mapping]] | None = None) -> dict:
    """Mean and CI over runs of every metric (module docstring), and each run's own values; the
    scoring protocol the reports share (:func:`scoring_of`) and the per-cell verdicts over runs
    (:func:`verdict_stats`; ``probes[i]``: run ``i``'s one-ulp rescorings, whose flips make cells
    undecided; none: no cell is)."""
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
    scoring = scoring_of(reports)
    verdicts = verdict_stats(reports, probes, reps=reps, confidence=confidence, seed=seed)
    return {"models": [str(r["model"]) for r in reports], "n_runs": len(reports), "n_conditions": len(keys),
            "confidence": confidence, "reps": reps,
            "method": "stratified bootstrap over runs within each condition (rliable's), percentile interval",
            "metrics": stats, "baseline_mean_reward": {n: float(v.mean()) for n, v in base.items()},
            "scoring": scoring, "verdicts": verdicts, "n_probes": [len(q) for q in (probes or [[]] * len(reports))],
            "markdown": _markdown(reports, stats, base, confidence) + _verdict_markdown(verdicts, scoring)}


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


def scoring_of(reports: Sequence[Mapping]) -> str:
    """The scoring protocol the reports share (``"legacy"`` for a report that records none), or a ``ValueError``."""
    found = {r.get("scoring", "legacy") for r in reports}
    if len(found) != 1:
        raise ValueError(f"reports: scored under different protocols {sorted(found)}: not comparable")
    return found.pop()


def verdict_stats(reports: Sequence[Mapping], probes: Sequence[Sequence[Mapping]] | None = None, *,
                  reps: int = 2000, confidence: float = 0.95, seed: int = 0) -> dict:
    """Per reference (:func:`agents.compare.row_verdicts`, ``both_rules`` included) and class
    (:data:`agents.verdicts.CLASSES` and ``undecided``): the mean over runs of the fraction of cells
    in the class, its stratified-bootstrap CI over runs within each cell (:func:`stratified_bootstrap_ci`
    of the runs x cells 0/1 matrix) and each run's fraction.

    ``probes[i]``: the reports of run ``i`` rescored under one-ulp changes (same conditions); a cell
    whose class differs in any of them is undecided and counts in no class
    (:func:`agents.verdicts.undecided`). Without probes no cell is undecided."""
    from .compare import row_verdicts
    from .verdicts import CLASSES, undecided

    if probes is not None and len(probes) != len(reports):
        raise ValueError(f"probes: one list per report ({len(reports)}), got {len(probes)}")
    cells = [_cells(r) for r in reports]
    if any(c != cells[0] for c in cells):
        raise ValueError("reports: the runs were scored on different conditions; verdicts pair cells by condition")
    runs = []
    for i, rep in enumerate(reports):
        v = row_verdicts(rep["conditions"])
        for p in (probes[i] if probes else ()):
            if _cells(p) != cells[i]:
                raise ValueError(f"probes[{i}]: a probe must rescore its report's conditions, in order "
                                 f"({rep.get('model', i)})")
        pv = [row_verdicts(p["conditions"]) for p in (probes[i] if probes else ())]
        und = {ref: undecided(v[ref], [p[ref] for p in pv]) for ref in v}
        runs.append((v, und))
    refs = [ref for ref in runs[0][0] if all(ref in v for v, _ in runs)]
    out: dict = {}
    for ref in refs:
        out[ref] = {}
        for c in CLASSES + ("undecided",):
            m = np.array([u[ref] if c == "undecided" else v[ref][c] & ~u[ref] for v, u in runs], dtype=float)
            point, lo, hi = stratified_bootstrap_ci(m, np.mean, reps=reps, confidence=confidence, seed=seed)
            out[ref][c] = {"mean": _num(point[0]), "ci_low": _num(lo[0]), "ci_high": _num(hi[0]),
                           "per_run": [float(x) for x in m.mean(axis=1)], "cells": int(m.shape[1])}
    return out


def _cells(report: Mapping) -> list[tuple]:
    return [(float(c["mu"]), float(c.get("alpha", 1.0)), float(c["Omega"])) for c in report["conditions"]]


def _verdict_markdown(stats: Mapping, scoring: str) -> str:
    lines = ["", f"Verdicts per cell (scoring {scoring!r}; fraction of cells, mean over runs [CI]; "
             "undecided cells count in no class):", "",
             "| reference | at least as good | better | worse | undecided |", "|---|---|---|---|---|"]
    for ref, d in stats.items():
        lines.append(f"| {ref} | " + " | ".join(f"{d[c]['mean']:.3f} [{d[c]['ci_low']:.3f}, {d[c]['ci_high']:.3f}]"
                                                for c in ("at_least", "better", "worse", "undecided")) + " |")
    return "\n".join(lines) + "\n"


def aggregate_files(paths: Sequence[str | Path], *, reps: int = 2000, seed: int = 0,
                    probe_paths: Sequence[Sequence[str | Path]] | None = None) -> dict:
    """:func:`aggregate_reports` of ``compare.json`` files (``probe_paths[i]``: run ``i``'s one-ulp
    rescorings, :mod:`agents.ulp_probe`), with rliable's probability of improvement of the learned
    schedule over each reference of :data:`IMPROVEMENT_OVER` (a deterministic rule's runs are copies
    of its one score per condition) and the learned rewards per condition."""
    from rliable import metrics as rm

    reports = [json.loads(Path(p).read_text()) for p in paths]
    for rep, p in zip(reports, paths):
        rep.setdefault("model", str(p))
    if probe_paths is not None and len(probe_paths) != len(reports):
        raise ValueError(f"probe_paths: one list per report ({len(reports)}), got {len(probe_paths)}")
    probes = None if probe_paths is None else [[json.loads(Path(q).read_text()) for q in qs] for qs in probe_paths]
    agg = aggregate_reports(reports, reps=reps, seed=seed, probes=probes)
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

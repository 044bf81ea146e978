"""The published models rescored under the paired protocol, on both held-out sets, with the ulp probes.

For each seed of a setting (``A``, ``B_residual``) and each held-out set of :mod:`agents.heldout`
(``grid``, ``random``): ``chatter-gym compare`` with ``scoring="paired"`` (:mod:`agents.verdicts`:
K episodes per cell on the same seeds for every policy, the oracle searched on other seeds) into
``seed_<n>/paired_<set>/compare.json``; then the learned schedule and the references of the verdicts
rescored with the coefficients of every action map moved by one ulp up and down
(:func:`agents.ulp_probe.shifted_maps`: each ``c1, c2, m`` the env applies, so every gain the kernel
receives moves by one ulp too) into ``seed_<n>/paired_<set>_<probe>/compare.json``. A cell whose verdict class
differs under a probe is undecided (:func:`agents.verdicts.undecided`). Every file is written once
and skipped when present, so an interrupted run resumes::

    python -m studies.learned_schedules.protocol run --setting A --seeds 0 1 2 [--sets grid random] [--out OUT]
    python -m studies.learned_schedules.protocol summary [--root OUT]   # the "before" table (reads, writes nothing)
    python -m studies.learned_schedules.protocol oracle [--root OUT]    # the oracle in and out of sample
    python -m studies.learned_schedules.protocol spread --setting A --seeds 0 1 2   # the spread that chose K
    python -m studies.learned_schedules.protocol table --setting A [--root OUT]  # refresh OUT/A/oracle_table/

Run a seed's reports and probes in one call: the oracle's cache key holds the physics fingerprint,
and a probe of a report scored by other code is refused (:func:`agents.ulp_probe.probe_report`).
Figures and the K choice: README.md beside this module, "The published models under the paired
protocol".
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
from pathlib import Path

import numpy as np

from agents.ulp_probe import PROBES, probe_report, shifted_maps

__all__ = ["PROBES", "shifted_maps", "score_seed", "probe_report", "set_summary", "before_table", "spread",
           "spread_stats", "spread_table", "oracle_optimism", "seed0_report", "setting_scoring", "setting_table", "refresh_table",
           "TABLE_DIR", "TABLE_SETTINGS", "main"]

DEFAULT_ROOT = Path("models") / "study"
#: The settings of record (the README's headline).
SETTINGS = ("A", "B_residual")


def _sets(report_env: dict) -> dict:
    from agents.heldout import heldout_sets
    from chatter_gym.envs.conditions import DEFAULT_RANGES  # the env's own, for a report that names none

    return heldout_sets(tuple(report_env.get("mu_range", DEFAULT_RANGES["mu"])),
                        tuple(report_env.get("Omega_range", DEFAULT_RANGES["Omega"])))


def score_seed(setting: str, seed: int, root=DEFAULT_ROOT, *, out=None, sets=("grid", "random"),
               probes=tuple(PROBES), n_jobs: int = 1, cache_dir=None) -> list[Path]:
    """Write (unless present) every paired report and probe of one seed of ``root`` (the models)
    under ``out`` (default ``root``: ``out/<setting>/seed_<n>/paired_*``); returns their paths."""
    from agents.compare import compare

    run = Path(root) / setting / f"seed_{int(seed)}"
    dest = Path(root if out is None else out) / setting / f"seed_{int(seed)}"
    env = json.loads((run / "compare" / "compare.json").read_text())["env_kwargs"]
    written = []
    for name in sets:
        base_path = dest / f"paired_{name}" / "compare.json"
        if not base_path.exists():
            print(f"[protocol] {setting} seed {seed}: {name}, paired", file=sys.stderr, flush=True)
            compare(run, conditions=_sets(env)[name], out_dir=base_path.parent, scoring="paired", plot=False,
                    n_jobs=n_jobs, protocol="hybrid", cache_dir=cache_dir)
        written.append(base_path)
        base = json.loads(base_path.read_text())
        for probe in probes:
            path = dest / f"paired_{name}_{probe}" / "compare.json"
            if not path.exists():
                print(f"[protocol] {setting} seed {seed}: {name}, {probe}", file=sys.stderr, flush=True)
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_text(json.dumps(probe_report(run, base, PROBES[probe], cache_dir=cache_dir), indent=1, default=float))
            written.append(path)
    return written


#: A setting's oracle table kept beside its reports (``<root>/<setting>/oracle_table/``): the
#: searches and the refinement of ``oracle_table`` at the physics the reports were scored with, one
#: oracle-cache file each (their keys hold the physics fingerprint: other code never reads them).
TABLE_DIR = "oracle_table"
#: The settings whose reports score ``oracle_table`` (B's measured env scores ``hb_identify`` instead).
TABLE_SETTINGS = ("A",)


def seed0_report(setting: str, root=DEFAULT_ROOT) -> dict:
    """Seed 0's paired report on the grid (``<root>/<setting>/seed_0/paired_grid/compare.json``)."""
    return json.loads((Path(root) / setting / "seed_0" / "paired_grid" / "compare.json").read_text())


def setting_scoring(setting: str, root=DEFAULT_ROOT) -> tuple[dict, str]:
    """The env arguments (with the evaluation's episode length) and the protocol that a setting's
    paired reports are scored with, from :func:`seed0_report`."""
    report = seed0_report(setting, root)
    return {**report["env_kwargs"], "max_episode_steps": report["episode_steps"]}, report["protocol"]


def setting_table(setting: str, root=DEFAULT_ROOT, *, cache_dir=None, **table_kwargs):
    """The ``oracle_table`` that a setting's paired reports score, built as :func:`agents.compare.compare`
    builds it, on :func:`setting_scoring`'s env arguments and protocol.

    ``cache_dir``: the oracle cache to read and fill (default baselines'); ``table_kwargs`` go to
    :class:`baselines.table.OracleTablePolicy` (its default grid, budget and seeds are the study's)."""
    from baselines.table import OracleTablePolicy

    if setting not in TABLE_SETTINGS:
        raise ValueError(f"setting must be one of {TABLE_SETTINGS} (the settings whose reports score oracle_table), "
                         f"got {setting!r}")
    kw, scoring_protocol = setting_scoring(setting, root)
    return OracleTablePolicy(kw, protocol=scoring_protocol, cache_dir=cache_dir, **table_kwargs)


def refresh_table(setting: str, root=DEFAULT_ROOT, **table_kwargs) -> Path:
    """Rebuild ``<root>/<setting>/oracle_table/`` for the code as it is: the table's files alone, from
    an empty cache (a file of other physics is dropped, none is reused); returns the directory."""
    import shutil
    import tempfile

    dest = Path(root) / setting / TABLE_DIR
    with tempfile.TemporaryDirectory() as tmp:
        setting_table(setting, root, cache_dir=tmp, progress=True, **table_kwargs)
        shutil.rmtree(dest, ignore_errors=True)
        shutil.copytree(tmp, dest)
    return dest


def set_summary(setting: str, name: str, root=DEFAULT_ROOT, *, probes=tuple(PROBES), reps: int = 2000) -> dict:
    """:func:`agents.aggregate.aggregate_files` of the seeds found for one setting and held-out set,
    the seeds' probes making cells undecided (a seed without all its probes is left out)."""
    from agents.aggregate import aggregate_files

    base = sorted((Path(root) / setting).glob(f"seed_*/paired_{name}/compare.json"))
    pairs = [(p, [p.parent.parent / f"paired_{name}_{q}" / "compare.json" for q in probes]) for p in base]
    pairs = [(p, qs) for p, qs in pairs if all(q.exists() for q in qs)]
    if not pairs:
        raise ValueError(f"no paired reports with their probes under {Path(root) / setting}/seed_*/paired_{name}/")
    return aggregate_files([p for p, _ in pairs], probe_paths=[qs for _, qs in pairs], reps=reps)


def _ci(d, scale=100.0, fmt="{:.0f}") -> str:
    return f"{fmt.format(scale * d['mean'])} [{fmt.format(scale * d['ci_low'])}, {fmt.format(scale * d['ci_high'])}]"


def before_table(root=DEFAULT_ROOT, *, reps: int = 2000) -> str:
    """One markdown table: per setting and held-out set, the learned mean reward [CI], the references',
    and the verdict fractions (%) against each reference and both rules at once, with the undecided
    cells; then the oracle share over each rule [CI] and the platform the reports record."""
    refs = {"A": ("hb_reward_rule", "mu_star_rule", "both_rules", "oracle_table", "oracle"),
            "B_residual": ("hb_reward_rule", "mu_star_rule", "both_rules", "hb_identify", "oracle")}
    lines = ["| setting, set (seeds x cells) | learned mean [CI] | reference | reference mean | at least as good % "
             "| better % | worse % | undecided % |", "|---|---|---|---|---|---|---|---|"]
    notes, elsewhere = [], set()
    for setting, names in refs.items():
        for name in ("grid", "random"):
            try:
                s = set_summary(setting, name, root, reps=reps)
            except ValueError:
                continue
            m = s["metrics"]["mean_reward"]
            head = f"{setting}, {name} ({s['n_runs']} x {s['n_conditions']}) | {m['mean']:.3f} [{m['ci_low']:.3f}, " \
                   f"{m['ci_high']:.3f}]"
            for ref in names:
                if ref not in s["verdicts"]:
                    continue
                v = s["verdicts"][ref]
                refmean = "" if ref == "both_rules" else f"{s['baseline_mean_reward'][ref]:.3f}"
                lines.append(f"| {head} | {ref} | {refmean} | "
                             + " | ".join(_ci(v[c]) for c in ("at_least", "better", "worse", "undecided")) + " |")
                head = " | "
            shares = [f"{r} {d['mean']:.3f} [{d['ci_low']:.3f}, {d['ci_high']:.3f}]" for r in ("hb_reward_rule", "mu_star_rule")
                      if (d := s["metrics"].get(f"oracle_share_over_{r}")) is not None]
            if shares:
                notes.append(f"- {setting}, {name}: oracle share over " + "; over ".join(shares))
            elsewhere |= set(s["platform"]["other"]) | set(s["platform"]["unrecorded"])
    from agents.provenance import platform_record

    here = platform_record()
    lines += [""] + notes + ["", f"Platform: {platform.machine()}, " + ", ".join(f"{k} {here[k]}" for k in sorted(here))
                             + (f"; reports scored elsewhere or unrecorded: {sorted(elsewhere)}" if elsewhere
                                else "; every report was scored on it")]
    return "\n".join(lines)


#: K of the spread measurement (``spread``): enough for an sd to about 13 % (1 / sqrt(2 (K - 1))).
SPREAD_EPISODES = 32
#: References whose paired differences choose K (the verdicts' rules and the table).
SPREAD_REFERENCES = ("mu_star_rule", "hb_reward_rule", "oracle_table")


def spread(setting: str, seeds, out_root, root=DEFAULT_ROOT, *, sets=("grid", "random"), k: int = SPREAD_EPISODES,
           n_jobs: int = 1, cache_dir=None) -> list[Path]:
    """Paired reports with ``k`` episodes a cell and no oracle (it is not a verdict's rule) of each
    seed and held-out set, into ``out_root/<setting>_seed_<n>_<set>/compare.json`` (skipped when present)."""
    from agents.compare import compare

    written = []
    for seed in seeds:
        run = Path(root) / setting / f"seed_{int(seed)}"
        env = json.loads((run / "compare" / "compare.json").read_text())["env_kwargs"]
        for name in sets:
            out = Path(out_root) / f"{setting}_seed_{int(seed)}_{name}"
            if not (out / "compare.json").exists():
                print(f"[protocol] spread: {setting} seed {seed}, {name}, K = {k}", file=sys.stderr, flush=True)
                compare(run, conditions=_sets(env)[name], out_dir=out, scoring="paired", n_episodes=k, oracle=False,
                        plot=False, n_jobs=n_jobs, protocol="hybrid", cache_dir=cache_dir)
            written.append(out / "compare.json")
    return written


def spread_stats(reports, refs=SPREAD_REFERENCES, *, tol: float | None = None, ks=(8, 16, 32, 64)) -> dict:
    """Per reference: the sd (ddof 1) of the per-episode difference learned - reference over the
    seed-cells of ``reports`` where the two differ at all, its quantiles, the K that puts the normal
    interval's half-width within ``tol`` at each quantile (:func:`agents.verdicts.episodes_needed`),
    and for each K of ``ks`` the fraction of those seed-cells whose half-width is within ``tol``."""
    from agents.compare import episode_matrix
    from agents.rules import TOLERANCE
    from agents.verdicts import episodes_needed

    tol = TOLERANCE if tol is None else float(tol)
    out = {}
    for ref in refs:
        sds, same = [], 0
        for rep in reports:
            rows = rep["conditions"]
            if not all(ref in r["policies"] for r in rows):
                continue
            d = episode_matrix(rows, "learned") - episode_matrix(rows, ref)
            sd = d.std(axis=1, ddof=1)
            same += int((np.abs(d).max(axis=1) == 0).sum())
            sds += [float(x) for x, dd in zip(sd, d) if np.abs(dd).max() > 0]
        if not sds:
            continue
        a = np.array(sds)
        q = {f"q{int(p)}": float(np.percentile(a, p)) for p in (50, 75, 90)} | {"max": float(a.max())}
        out[ref] = {"n_differ": len(a), "n_identical": same, **{f"sd_{n}": v for n, v in q.items()},
                    **{f"K_{n}": episodes_needed(v, tol) for n, v in q.items()},
                    **{f"within_tol_K{k}": float(np.mean(1.96 * a / np.sqrt(k) <= tol)) for k in ks}}
    return out


def spread_table(paths, *, ks=(8, 16, 32, 64)) -> str:
    """:func:`spread_stats` of the reports at ``paths`` as a markdown table."""
    reports = [json.loads(Path(p).read_text()) for p in paths]
    st = spread_stats(reports, ks=ks)
    k = {r["n_episodes"] for r in reports}
    lines = [f"sd of the paired difference learned - reference per episode ({len(reports)} reports, K = "
             f"{sorted(k)}; seed-cells where the two differ):", "",
             "| reference | cells differ / identical | sd median | sd q75 | sd q90 | sd max | K for h <= tol at "
             "median / q75 / q90 | " + " | ".join(f"h <= tol at K = {x}" for x in ks) + " |",
             "|---|---|---|---|---|---|---|" + "---|" * len(ks)]
    for ref, d in st.items():
        lines.append(f"| {ref} | {d['n_differ']} / {d['n_identical']} | {d['sd_q50']:.4f} | {d['sd_q75']:.4f} | "
                     f"{d['sd_q90']:.4f} | {d['sd_max']:.4f} | {d['K_q50']} / {d['K_q75']} / {d['K_q90']} | "
                     + " | ".join(f"{100 * d[f'within_tol_K{x}']:.0f} %" for x in ks) + " |")
    return "\n".join(lines)


def oracle_optimism(paths, cache_dir=None) -> dict:
    """What searching the oracle on other episodes does to its figure, from paired reports (``paths``)
    and the oracle cache their scoring wrote: per cell, the oracle's headroom over the best constant
    baseline (:data:`baselines.policies.CONSTANT_BASELINES`) on the episodes it was searched on (its
    cached ``reward`` and ``baseline_rewards``: in sample, as the legacy protocol scores it) and on
    the scoring episodes (out of sample, as the paired protocol scores it). Cells are deduplicated
    (the oracle does not depend on the model)."""
    from baselines.oracle import OracleBudget, oracle_request
    from baselines.oracle_cache import read_cached_oracle
    from baselines.policies import CONSTANT_BASELINES
    from chatter_gym.envs.registration import EPISODE_STEPS

    seen, rows = set(), []
    for path in paths:
        rep = json.loads(Path(path).read_text())
        kw = {**rep["env_kwargs"], "max_episode_steps": rep.get("episode_steps", EPISODE_STEPS)}
        for r in rep["conditions"]:
            cell = (r["mu"], r["alpha"], r["Omega"])
            if cell in seen or "oracle" not in r["policies"]:
                continue
            seen.add(cell)
            key, _ = oracle_request({k: r[k] for k in ("mu", "alpha", "Omega")}, env_kwargs=kw, seed=rep["search_seed"],
                                    n_episodes=rep["search_episodes"], budget=OracleBudget(), protocol=rep["protocol"])
            entry = read_cached_oracle(key, cache_dir)
            if entry is None:
                continue
            best_out = max(r["policies"][n]["reward"] for n in CONSTANT_BASELINES)
            best_in = max(entry["baseline_rewards"][n] for n in CONSTANT_BASELINES)
            rows.append({"x": r["mu"] * r["Omega"], "set": r["set"], "in_sample": entry["reward"] - best_in,
                         "out_of_sample": r["policies"]["oracle"]["reward"] - best_out})
    if not rows:
        raise ValueError("paths: no paired report whose oracle is in the cache")
    hi, ho = (np.array([x[k] for x in rows]) for k in ("in_sample", "out_of_sample"))
    return {"n_cells": len(rows), "headroom_in_sample": float(hi.mean()), "headroom_out_of_sample": float(ho.mean()),
            "below_best_constant_out_of_sample": int((ho < 0).sum()), "cells": rows}


def losses(setting: str, name: str, reference: str, root=DEFAULT_ROOT) -> list[dict]:
    """The cells of held-out set ``name`` where the learned schedule is *worse* than ``reference``
    (a policy or ``both_rules``) on some seed, sorted by mu*Omega: mu, Omega, x and the (seed, mean
    difference) pairs (the mean is None against ``both_rules``: it is a verdict on two differences)."""
    cells: dict = {}
    for path in sorted((Path(root) / setting).glob(f"seed_*/paired_{name}/compare.json")):
        seed = int(path.parent.parent.name.split("_")[1])
        for c in json.loads(path.read_text())["conditions"]:
            v = c["verdicts"].get(reference)
            if v and v["worse"]:
                cell = cells.setdefault((c["mu"], c["Omega"]), {"mu": c["mu"], "Omega": c["Omega"],
                                                                 "x": c["mu"] * c["Omega"], "seeds": []})
                cell["seeds"].append((seed, v.get("mean")))
    return sorted(cells.values(), key=lambda c: c["x"])


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m studies.learned_schedules.protocol", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="score seeds under the paired protocol with the ulp probes (resumable)")
    r.add_argument("--setting", required=True, choices=SETTINGS)
    r.add_argument("--seeds", type=int, nargs="+", required=True)
    r.add_argument("--sets", nargs="+", default=["grid", "random"], choices=["grid", "random"])
    r.add_argument("--root", default=str(DEFAULT_ROOT), help="the models (default %(default)s)")
    r.add_argument("--out", default=None, help="where the reports go (default: --root, beside the models)")
    r.add_argument("--n-jobs", type=int, default=1)
    r.add_argument("--cache-dir", default=None, help="oracle cache (default baselines')")
    s = sub.add_parser("summary", help="the 'before' table over the seeds found")
    s.add_argument("--root", default=str(DEFAULT_ROOT), help="the reports of 'run' (its --out)")
    s.add_argument("--reps", type=int, default=2000)
    v = sub.add_parser("spread", help="the sd of the paired differences that chooses K (writes --out, prints a table)")
    v.add_argument("--setting", required=True, choices=SETTINGS)
    v.add_argument("--seeds", type=int, nargs="+", required=True)
    v.add_argument("--sets", nargs="+", default=["grid", "random"], choices=["grid", "random"])
    v.add_argument("--root", default=str(DEFAULT_ROOT))
    v.add_argument("--out", default="runs/protocol_spread", help="where the K-episode reports go (default %(default)s)")
    v.add_argument("--episodes", type=int, default=SPREAD_EPISODES)
    v.add_argument("--n-jobs", type=int, default=1)
    v.add_argument("--cache-dir", default=None, help="oracle cache of oracle_table's searches (default baselines')")
    o = sub.add_parser("oracle", help="the oracle's headroom in sample (its search episodes) and out of sample")
    o.add_argument("--root", default=str(DEFAULT_ROOT), help="the reports of 'run' (its --out)")
    o.add_argument("--setting", default="A", choices=SETTINGS)
    o.add_argument("--cache-dir", default=None, help="the oracle cache 'run' wrote (default baselines')")
    t = sub.add_parser("table", help=f"rebuild <root>/<setting>/{TABLE_DIR}/: the setting's oracle table for this code")
    t.add_argument("--setting", default="A", choices=TABLE_SETTINGS)
    t.add_argument("--root", default=str(DEFAULT_ROOT), help="the reports of 'run' (its --out)")
    w = sub.add_parser("losses", help="the cells where the learned schedule is worse than a reference, per seed")
    w.add_argument("--root", default=str(DEFAULT_ROOT), help="the reports of 'run' (its --out)")
    w.add_argument("--setting", default="A", choices=SETTINGS)
    w.add_argument("--reference", default="both_rules")
    args = p.parse_args(argv)
    if args.cmd == "losses":
        for name in ("grid", "random"):
            for c in losses(args.setting, name, args.reference, args.root):
                seeds = ", ".join(f"seed {s}" + ("" if m is None else f" {m:+.3f}") for s, m in c["seeds"])
                print(f"{args.setting}, {name}: mu = {c['mu']:.3g}, Omega = {c['Omega']:.3g} (x = {c['x']:.3g}): {seeds}")
        return 0
    if args.cmd == "table":
        dest = refresh_table(args.setting, args.root)
        print(f"{args.setting}: {len(list(dest.glob('*.json')))} files in {dest}")
        return 0
    if args.cmd == "oracle":
        for name in ("grid", "random"):
            paths = sorted((Path(args.root) / args.setting).glob(f"seed_*/paired_{name}/compare.json"))
            if paths:
                st = oracle_optimism(paths, args.cache_dir)
                print(f"{args.setting}, {name} ({st['n_cells']} cells): the oracle's mean headroom over the best constant "
                      f"baseline {st['headroom_in_sample']:+.4f} on its search episodes, "
                      f"{st['headroom_out_of_sample']:+.4f} on the scoring episodes; below that baseline there on "
                      f"{st['below_best_constant_out_of_sample']} cells")
        return 0
    if args.cmd == "spread":
        paths = spread(args.setting, args.seeds, args.out, args.root, sets=tuple(args.sets), k=args.episodes,
                       n_jobs=args.n_jobs, cache_dir=args.cache_dir)
        print(spread_table(paths))
        return 0
    if args.cmd == "run":
        for seed in args.seeds:
            score_seed(args.setting, seed, args.root, out=args.out, sets=tuple(args.sets), n_jobs=args.n_jobs,
                       cache_dir=args.cache_dir)
        return 0
    print(before_table(args.root, reps=args.reps))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

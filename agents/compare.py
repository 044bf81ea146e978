r"""The learned schedule against every baseline on held-out conditions (``chatter-gym compare``).

Held-out grid (:func:`heldout_conditions`): :math:`\mu \in \{5\cdot10^{-4}, 3\cdot10^{-3},
1.5\cdot10^{-2}, 6\cdot10^{-2}, 0.2\}` x :math:`\Omega \in \{0.5, 4, 12, 30, 300\}`
(``HELDOUT_MU``, ``HELDOUT_OMEGA``), alpha = 1, a fixed episode seed. Training draws mu, Omega
log-uniformly from continuous ranges (default [1e-3, 1e-1] x [1, 100]), so no grid point is a
training condition (probability 0); the inner 3 x 3 points lie between the training samples, the
outer ring (16 points) outside the training ranges.

Summary (per-step reward of :func:`baselines.evaluate_policies`, one value per condition;
``hb`` = max(sta_hb_amplitude, sta_hb_power) reward on that condition):

* ``fraction_at_least_hb``: fraction of conditions with learned >= hb.
* ``median_improvement_over_hb``: median over conditions of learned - hb (reward units).
* ``oracle_share``: sum(learned - hb) / sum(oracle - hb), both sums over the conditions where
  oracle > hb: the share of the oracle's total improvement over the best HB design that the learned
  schedule captures (can be negative; ``None`` if the oracle never beats HB or was not run).
  Pooling the sums keeps conditions where the oracle gains almost nothing from dominating;
  ``oracle_share_median`` (median of the per-condition ratios) is reported beside it.
* ``mean_reward``: policy name -> mean reward over the conditions.
* the comparison with the two reference rules (``mu_star_rule``, ``hb_reward_rule``), with the
  tolerance 0.01: ``fraction_at_least_mu_star_rule``, ``fraction_at_least_hb_reward_rule``,
  ``oracle_share_over_*``, ``fraction_at_least_model_based`` (:mod:`agents.rules`).

The same summary restricted to the conditions inside the training ranges is under ``in_range``, to
those outside under ``beyond`` (:func:`report_summary`; ``compare.md`` shows a part only where it
holds some conditions but not all).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from chatter_gym.envs.registration import EPISODE_STEPS

from .provenance import platform_record
from .rules import rule_summary

__all__ = ["compare", "heldout_conditions", "summarize", "TrackingRule", "verdict_summary", "row_verdicts", "episode_matrix",
           "VERDICT_REFERENCES", "verdict_markdown"]

HELDOUT_MU = (5e-4, 3e-3, 1.5e-2, 6e-2, 0.2)
HELDOUT_OMEGA = (0.5, 4.0, 12.0, 30.0, 300.0)
POLICY_ORDER = ("learned", "sta_classical", "sta_hb_amplitude", "sta_hb_power", "fosmc", "mu_star_rule",
                "sta_hb_reward", "hb_reward_rule", "hb_identify", "oracle_table", "oracle")
_HB = ("sta_hb_amplitude", "sta_hb_power")


def heldout_conditions(mu_range=(1e-3, 1e-1), Omega_range=(1.0, 100.0)) -> list[dict]:
    """The held-out grid; ``set`` is ``"between"`` inside the training ranges, else ``"beyond"``."""
    out = []
    for Om in HELDOUT_OMEGA:
        for mu in HELDOUT_MU:
            inside = mu_range[0] <= mu <= mu_range[1] and Omega_range[0] <= Om <= Omega_range[1]
            out.append({"set": "between" if inside else "beyond", "mu": mu, "alpha": 1.0, "Omega": Om})
    return out


def _key(r: Mapping) -> tuple:
    return (r["mu"], r["alpha"], r["Omega"])


def table_by_condition(records: Sequence[Mapping]) -> list[dict]:
    """Records regrouped: one row per condition, ``row[policy] = record``, in first-seen order."""
    rows: dict[tuple, dict] = {}
    for r in records:
        row = rows.setdefault(_key(r), {"mu": r["mu"], "alpha": r["alpha"], "Omega": r["Omega"],
                                        "set": r.get("set", ""), "policies": {}})
        row["policies"][r["policy"]] = dict(r)
    return list(rows.values())


def summarize(rows: Sequence[Mapping]) -> dict:
    """The summary keys (module docstring) over ``rows`` of :func:`table_by_condition`."""
    names = [n for n in POLICY_ORDER if all(n in r["policies"] for r in rows)]
    rew = {n: np.array([r["policies"][n]["reward"] for r in rows], float) for n in names}
    out = {"n_conditions": len(rows),
           "mean_reward": {n: float(rew[n].mean()) if len(rows) else math.nan for n in names}}
    if not rows or "learned" not in rew or not all(h in rew for h in _HB):
        return {**out, "fraction_at_least_hb": None, "median_improvement_over_hb": None, "oracle_share": None,
                "oracle_share_median": None, **(rule_summary(rew) if rows else {})}
    hb = np.maximum(rew[_HB[0]], rew[_HB[1]])
    gain = rew["learned"] - hb
    out.update(fraction_at_least_hb=float(np.mean(gain >= 0)), median_improvement_over_hb=float(np.median(gain)),
               oracle_share=None, oracle_share_median=None, n_oracle_above_hb=0)
    out.update(rule_summary(rew))  # against the two reference rules, with the tolerance (agents/rules.py)
    if "oracle" in rew:
        head = rew["oracle"] - hb
        above = head > 0
        out["n_oracle_above_hb"] = int(above.sum())
        if above.any():
            out["oracle_share"] = float(gain[above].sum() / head[above].sum())
            out["oracle_share_median"] = float(np.median(gain[above] / head[above]))
        out["oracle_at_least_hb"] = float(np.mean(head >= 0))
    return out


def report_summary(rows: Sequence[Mapping]) -> dict:
    """:func:`summarize` of all ``rows``, with the same over the rows inside the training ranges
    (``set == "between"``) under ``in_range`` and over the others under ``beyond``."""
    summary = summarize(rows)
    summary["in_range"] = summarize([r for r in rows if r["set"] == "between"])
    summary["beyond"] = summarize([r for r in rows if r["set"] == "beyond"])
    return summary


def _check_model_spaces(model_path: Path, env_kwargs: Mapping) -> None:
    """Refuse a model whose spaces are not those of the env its config describes."""
    import gymnasium as gym
    from stable_baselines3 import PPO

    from .rundir import RunDirError

    model = PPO.load(str(model_path), device="cpu")
    env = gym.make("Chattering-v0", **env_kwargs)
    for name in ("observation_space", "action_space"):
        if getattr(model, name).shape != getattr(env, name).shape:
            raise RunDirError(f"{model_path}: its {name} {getattr(model, name)} is not that of the env in "
                              f"config.yml ({getattr(env, name)}): the model and config belong to different runs")
    env.close()


class TrackingRule:
    """A rule given the *true* current condition through the ``"full"`` observation, step by step
    (no ``for_condition``): the informed reference when the condition drifts within an episode."""

    observation = "full"
    controller = "hybrid"

    def __init__(self, rule):
        self.rule, self.name = rule, rule.name

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        return self.rule.predict(observation, state, episode_start, deterministic)


def comparison_policies(model_path: str, env_kwargs: Mapping, *, oracle: bool = True, table: bool = True,
                        cache_dir=None, oracle_kwargs: Mapping | None = None, protocol: str = "family",
                        progress: bool = False) -> dict:
    """The learned model (by path) and every baseline for its env arguments.

    ``"measured"`` models (setting B) meet ``hb_identify`` (measured too) and the rules given the
    true condition (``"full"`` observation; :class:`TrackingRule` under drift); ``"full"`` models
    meet ``oracle_table`` (``table``). ``progress``: the oracle's searches report on stderr."""
    from baselines import make_baselines

    kw = dict(env_kwargs)
    measured = kw.get("observation", "full") == "measured"
    ok = dict(oracle_kwargs or {})
    full_kw = {**kw, "observation": "full"}
    from baselines.saved import SavedModelPolicy

    # the learned model acts in the env it was trained in (its controller: "residual" actions too)
    learned = SavedModelPolicy(model_path, controller="residual" if kw.get("actions") == "residual"
                               else kw.get("controller"), name="learned")
    pols = {"learned": learned, **make_baselines(full_kw if measured else kw, oracle=oracle, cache_dir=cache_dir, **ok)}
    if measured:
        from baselines.identify import HbIdentifyPolicy

        pols["hb_identify"] = HbIdentifyPolicy(env_kwargs=kw)
        if kw.get("drift", 0.0) > 0:
            for name in ("mu_star_rule", "hb_reward_rule"):
                pols[name] = TrackingRule(pols[name])
    elif table:
        from baselines.table import OracleTablePolicy

        # progress: a line and a bar while its searches not cached yet run (in the constructor)
        pols["oracle_table"] = OracleTablePolicy(kw, cache_dir=cache_dir, protocol=protocol, progress=progress, **ok)
    if progress and "oracle" in pols:
        pols["oracle"].progress = True  # a line and a bar while it searches the conditions not cached
    return pols


def _evaluation_kwargs(cfg: Mapping, env_kwargs: dict, drift: float | None) -> tuple[dict, dict]:
    """The run's env arguments (drift overridden) and the evaluation's: the protocol's episode
    length (20 decisions for Chattering-v0), whatever the training episodes were."""
    if drift is not None:
        env_kwargs = {**env_kwargs, "drift": float(drift)}
    return env_kwargs, {**env_kwargs, "max_episode_steps": cfg.get("compare_episode_steps", EPISODE_STEPS)}


def compare(model_dir: str | Path, *, conditions: Sequence[Mapping] | None = None, n_jobs: int = 1,
            seed: int | None = None, out_dir: str | Path | None = None, n_episodes: int | None = None, oracle: bool = True,
            cache_dir: str | Path | None = None, oracle_kwargs: Mapping | None = None, plot: bool = True,
            progress: bool = False, backend: str = "local", address: str | None = None, executor=None,
            table: bool = True, drift: float | None = None, protocol: str = "hybrid", scoring: str = "legacy") -> dict:
    """Evaluate ``model_dir/model.zip`` and every baseline on held-out conditions; write the report.

    Parameters
    ----------
    model_dir : path
        A directory written by :func:`agents.training.train` (``model.zip`` + ``config.yml``).
    conditions : sequence of mappings or None
        Default :func:`heldout_conditions` (from the training ranges in ``config.yml``).
    n_jobs, seed, n_episodes : int
        Passed to :func:`baselines.evaluate_policies` (episode ``e`` uses seed ``seed + e``);
        ``seed`` and ``n_episodes`` default to the scoring protocol's (:func:`agents.verdicts.scoring_settings`).
    scoring : "legacy" (default) or "paired" (:data:`agents.verdicts.SCORING`)
        ``"legacy"``: one episode at seed 0, the oracle searched on it (the published reports).
        ``"paired"``: :data:`agents.verdicts.PAIRED_EPISODES` episodes per cell, the same seeds for
        every policy, the oracle searched on other seeds (:data:`agents.verdicts.SEARCH_SEED`); each
        row gets ``verdicts`` (mean difference, its bootstrap CI, the classes) against every
        reference, and the summary their fractions (:func:`verdict_summary`).
    backend, address, executor :
        Where the oracle searches (one task per condition) and the evaluation run
        (:mod:`chatter_gym.execution`; passed to :func:`baselines.evaluate_policies`).
    progress : bool
        On stderr: a line and a bar for the oracle's searches not cached yet, a bar over the
        evaluated conditions.
    out_dir : path or None
        Where ``compare.md``, ``compare.json`` and ``gains.png`` go (default ``model_dir/compare``).
    oracle : bool
        Include the simulation oracle (slow on first use; cached in ``cache_dir``).
    cache_dir : path or None
        Oracle cache (default: baselines' default, ``$CHATTER_GYM_ORACLE_CACHE`` or
        ``runs/oracle_cache``, so repeated comparisons and demos share it).
    oracle_kwargs : mapping or None
        Extra arguments of :class:`baselines.OraclePolicy` (e.g. ``budget``).
    plot : bool
        Write ``gains.png`` (needs matplotlib).
    table : bool
        Include ``oracle_table`` ("full" models; 16 oracle searches on training conditions, cached).
    drift : float or None
        Override the env's drift for the evaluation (setting B is compared with and without it).
    protocol : "hybrid" (default) or "family"
        Where a design of one family (a rule, the oracle, the table) is scored
        (:data:`baselines.rollout.PROTOCOLS`): ``"hybrid"``, in the learned schedule's env with its
        STA warm-up, so that every policy starts from the same state; ``"family"``, in its
        family's env (a FOSMC choice starts after a FOSMC warm-up).

    Returns
    -------
    dict
        ``{"model", "env_kwargs", "seed", "n_episodes", "protocol", "physics", "platform", "summary",
        "conditions", "files"}`` (``physics``: :func:`baselines.oracle.physics_fingerprint` of the scoring
        code; ``platform``: :func:`agents.provenance.platform_record`, the machine's); each row of
        ``conditions`` has ``mu, alpha, Omega, set`` and ``policies``: name -> the full record of
        :func:`baselines.evaluate_policies` (amplitude, power, reward, gains, HB predictions, ...).
    """
    from baselines import evaluate_policies
    from chatter_gym.envs.registration import env_kwargs_of

    from .rundir import check_run
    from .verdicts import scoring_settings

    model_dir = Path(model_dir)
    plan = scoring_settings(scoring, n_episodes, seed)  # bad or overlapping seeds: refused before any work
    seed, n_episodes = plan["seed"], plan["n_episodes"]
    search = {} if scoring == "legacy" else {"search_seed": plan["search_seed"], "search_episodes": plan["search_episodes"]}
    cfg = check_run(model_dir)  # a complete run, or a clear error (never an old model under new settings)
    # the learned policy, the baselines and the oracle act in the box it was trained in (c2 >= 1.1)
    env_kwargs = env_kwargs_of(cfg["env_id"], cfg.get("env_kwargs"))  # a variant id's arguments first
    _check_model_spaces(model_dir / "model.zip", env_kwargs)
    env_kwargs, eval_kwargs = _evaluation_kwargs(cfg, env_kwargs, drift)
    if conditions is None:
        conditions = heldout_conditions(env_kwargs.get("mu_range", (1e-3, 1e-1)),
                                        env_kwargs.get("Omega_range", (1.0, 100.0)))
    out = Path(out_dir) if out_dir is not None else model_dir / "compare"
    out.mkdir(parents=True, exist_ok=True)
    cache = None if cache_dir is None else str(cache_dir)
    if progress:
        from .training import note_if_compiling

        note_if_compiling("compare")  # a compare without a training before it compiles the simulator here
    policies = comparison_policies(str(model_dir / "model.zip"), eval_kwargs, oracle=oracle, table=table,
                                   cache_dir=cache, oracle_kwargs=oracle_kwargs, protocol=protocol, progress=progress)
    records = evaluate_policies(policies, conditions, env_kwargs=eval_kwargs, n_episodes=n_episodes, seed=seed,
                                n_jobs=n_jobs, progress=progress, backend=backend, address=address, executor=executor,
                                protocol=protocol, **search)
    rows = table_by_condition(records)
    summary = report_summary(rows)
    if scoring == "paired":
        summary["verdicts"] = verdict_summary(rows)
    # "physics": the code that scored it (the oracle cache's key), so agents.aggregate can flag a
    # report kept across a physics change instead of reading it as today's numbers
    report = {"model": str(model_dir), "env_kwargs": env_kwargs, "seed": seed, "n_episodes": n_episodes,
              "episode_steps": eval_kwargs["max_episode_steps"], "protocol": protocol, "scoring": scoring, **search,
              "physics": _physics(), "platform": platform_record(), "summary": summary, "conditions": rows, "files": {}}
    return _write_report(report, out, plot)


#: References of the per-cell verdicts (where present), then the two rules at once under ``both_rules``.
VERDICT_REFERENCES = ("mu_star_rule", "hb_reward_rule", "hb_identify", "oracle_table", "oracle")


def episode_matrix(rows: Sequence[Mapping], name: str) -> np.ndarray:
    """Rewards (cells, episodes) of policy ``name`` in ``rows``: its ``episode_rewards``, or its one
    ``reward`` in a report written before they were recorded (one episode: the legacy protocol)."""
    out = [p.get("episode_rewards") or [p["reward"]] for p in (r["policies"][name] for r in rows)]
    if len({len(e) for e in out}) > 1:
        raise ValueError(f"rows: policy {name!r} has different numbers of episodes across conditions")
    return np.array(out, dtype=float)


def row_verdicts(rows: Sequence[Mapping], *, tol: float | None = None) -> dict[str, dict[str, np.ndarray]]:
    """:func:`agents.verdicts.cell_verdicts` of the learned schedule against each reference of
    :data:`VERDICT_REFERENCES` in ``rows``, and ``both_rules`` (:func:`agents.verdicts.both`)."""
    from .verdicts import both, cell_verdicts

    if not rows or "learned" not in rows[0]["policies"]:
        return {}
    learned = episode_matrix(rows, "learned")
    out = {ref: cell_verdicts(learned, episode_matrix(rows, ref), tol=tol) for ref in VERDICT_REFERENCES
           if all(ref in r["policies"] for r in rows)}
    if "mu_star_rule" in out and "hb_reward_rule" in out:
        out["both_rules"] = both(out["mu_star_rule"], out["hb_reward_rule"])
    return out


def verdict_summary(rows: list[dict], *, tol: float | None = None) -> dict:
    """Per reference, the fraction of cells in each verdict class (:func:`agents.verdicts.class_fractions`);
    each row gets ``verdicts``: reference -> its mean difference, CI and classes."""
    from .verdicts import CLASSES, class_fractions

    v = row_verdicts(rows, tol=tol)
    for j, row in enumerate(rows):
        row["verdicts"] = {ref: {k: (bool(a[j]) if k in CLASSES else float(a[j])) for k, a in d.items()}
                           for ref, d in v.items()}
    return {ref: class_fractions(d) for ref, d in v.items()}


def verdict_markdown(report: Mapping) -> str:
    """``compare.md``'s section of a paired report: per reference the fraction of cells in each
    verdict class, then per cell the mean paired difference against each rule with its CI and class."""
    rows, v = report["conditions"], report["summary"].get("verdicts") or {}
    k = report["n_episodes"]
    lines = ["", f"## Verdicts ({k} paired episodes per cell, seeds {report['seed']}..{report['seed'] + k - 1}; "
             f"references searched on episodes {report.get('search_seed')}.. )", "",
             "| reference | at least as good | better | worse |", "|---|---|---|---|"]
    lines += [f"| {ref} | {d['at_least']:.2f} | {d['better']:.2f} | {d['worse']:.2f} |" for ref, d in v.items()]
    rules = [r for r in ("mu_star_rule", "hb_reward_rule") if r in v]
    if rules and rows and "verdicts" in rows[0]:
        lines += ["", "| set | mu | Omega | " + " | ".join(f"learned - {r} [CI]" for r in rules) + " |",
                  "|---|---|---|" + "---|" * len(rules)]
        for row in rows:
            cells = []
            for r in rules:
                d = row["verdicts"][r]
                tag = "better" if d["better"] else "worse" if d["worse"] else "at least" if d["at_least"] else "-"
                cells.append(f"{d['mean']:+.4f} [{d['ci_low']:+.4f}, {d['ci_high']:+.4f}] {tag}")
            lines.append(f"| {row['set']} | {row['mu']:g} | {row['Omega']:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _physics() -> str:
    from baselines.oracle import physics_fingerprint

    return physics_fingerprint()


def _write_report(report: dict, out: Path, plot: bool) -> dict:
    """``compare.md``, ``compare.json`` and (``plot``) the figures of a comparison, into ``out``."""
    from .report import plot_gains, write_markdown

    rows = report["conditions"]
    report["files"]["json"] = str(out / "compare.json")
    report["files"]["markdown"] = str(out / "compare.md")
    if plot:
        report["files"]["plot"] = str(plot_gains(rows, out / "gains.png"))
    write_markdown(report, out / "compare.md")
    if report.get("scoring") == "paired":
        with open(out / "compare.md", "a") as f:
            f.write(verdict_markdown(report))
    (out / "compare.json").write_text(json.dumps(report, indent=1, default=float))
    if plot and "hb_reward_rule" in rows[0]["policies"]:
        from .schedule_plot import plot_schedule

        report["files"]["schedule"] = str(plot_schedule([out / "compare.json"], out / "schedule.png"))
    return report

r"""Score any set of policies on pinned conditions of ``Chattering-v0``, on the same footing.

For each (policy, condition): ``n_episodes`` episodes, sub-env ``e`` seeded ``seed + e`` for every
policy (same phase, initial state and warm-up draw), the same simulator. Reported values are means
over the episode's decision steps, then over episodes:

``reward`` (per step; the oracle's objective), ``return`` (episode sum, SB3's ``evaluate_policy``),
``amplitude`` (sup abs(sigma)), ``frequency`` [rad/s], ``power``, the gains ``k1, k2, M``,
``sta_fraction``, and the HB prediction of the gains applied, ``hb_amplitude``, ``hb_frequency``,
``hb_power`` (000's closed forms, eqs. 12-18, nominal F = 0); ``diverged`` is the fraction of
diverged episodes (their A, P are left out of the means, their reward is the penalty).

A policy is anything with SB3's ``predict``. Its ``controller`` attribute picks the env family
(else inferred from an ``action_space``, else "sta"), an ``observation`` attribute the observation
mode (else ``env_kwargs``'). ``set_conditions(condition)`` is called if present (policies that
cannot observe the condition with ``"measured"``), and ``for_condition(condition, seed=,
n_episodes=, env_kwargs=, protocol=)`` if present replaces the policy on that condition (constant
policies: ``mu_star_rule``, ``oracle``). ``protocol`` (:data:`~baselines.rollout.PROTOCOLS`) says
where a policy of family "sta" or "fosmc" is scored: ``"family"``, in its family's env (a FOSMC
design then starts after a FOSMC warm-up); ``"hybrid"``, in the hybrid env with its actions lifted
exactly, so that every policy starts from the same state after the same warm-up. A ``str``/``Path`` value is a saved SB3 model
(:class:`~baselines.saved.SavedModelPolicy`): pass trained agents by path when ``n_jobs > 1``.

Where it runs: :mod:`chatter_gym.execution` (``backend="local"`` processes or ``"ray"``); a
policy with ``prefetch(conditions, executor, ...)`` (the oracle) first runs its per-condition
searches there.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from chatter_gym.hb import fosmc_closed_form, sta_closed_form
from chatter_gym.validation import check_int

from .rollout import check_protocol, episode_rewards, protocol_env, run_episodes
from .saved import SavedModelPolicy, infer_family

__all__ = ["default_conditions", "quick_conditions", "evaluate_policies", "RECORD_KEYS"]

RECORD_KEYS = ("policy", "controller", "set", "mu", "alpha", "Omega", "delta", "Delta", "reward", "reward_std",
               "return", "amplitude", "frequency", "power", "k1", "k2", "M", "sta_fraction", "hb_amplitude",
               "hb_frequency", "hb_power", "diverged", "n_episodes", "seed", "episode_rewards")


def default_conditions() -> list[dict]:
    """000's grid mu in {1e-3, 1e-2, 1e-1} x Omega in {1, 10, 100} (alpha = 1), then a sweep of
    13 log-spaced mu in [1e-3, 1e-1] at Omega = 10 (crossing mu* = 0.0125 and 0.0192)."""
    grid = [{"set": "grid", "mu": mu, "alpha": 1.0, "Omega": Om} for Om in (1.0, 10.0, 100.0)
            for mu in (1e-3, 1e-2, 1e-1)]
    sweep = [{"set": "sweep", "mu": float(mu), "alpha": 1.0, "Omega": 10.0} for mu in np.logspace(-3, -1, 13)
             if not any(math.isclose(mu, g, rel_tol=1e-9) for g in (1e-3, 1e-2, 1e-1))]
    return grid + sweep


def quick_conditions() -> list[dict]:
    """Three conditions (mu in {1e-3, 1e-2, 1e-1} at Omega = 10) for smoke runs."""
    return [{"set": "quick", "mu": mu, "alpha": 1.0, "Omega": 10.0} for mu in (1e-3, 1e-2, 1e-1)]


def _resolve(policy):
    return SavedModelPolicy(policy) if isinstance(policy, (str, Path)) else policy


def _family(policy) -> str:
    c = getattr(policy, "controller", None)
    if c is None and hasattr(policy, "action_space"):
        c = infer_family(policy.action_space)[0]
    return c or "sta"


def _hb(sta: bool, k1: float, k2: float, M: float, mu: float):
    try:
        return sta_closed_form(k1, k2, mu) if sta else fosmc_closed_form(M, mu)
    except ValueError:  # a zero gain has no HB orbit
        return None


def _mean(x: np.ndarray) -> float:
    x = x[np.isfinite(x)]
    return float(x.mean()) if x.size else math.nan


def _record(name: str, family: str, cond: Mapping, steps: dict, n_episodes: int, seed: int) -> dict:
    valid = steps["valid"]
    ok = valid & ~steps["diverged"].astype(bool)
    rewards = episode_rewards(steps)
    hb = {"amplitude": [], "frequency": [], "power": []}
    for t, e in zip(*np.nonzero(valid)):
        p = _hb(bool(steps["sta"][t, e]), steps["k1"][t, e], steps["k2"][t, e], steps["M"][t, e], float(cond["mu"]))
        for k in hb:
            hb[k].append(getattr(p, k) if p else math.nan)
    alpha = float(cond.get("alpha", 1.0))
    rec = {"policy": name, "controller": family, "set": cond.get("set", ""), "mu": float(cond["mu"]),
           "alpha": alpha, "Omega": float(cond["Omega"]), "delta": alpha, "Delta": alpha * float(cond["Omega"]),
           "reward": float(rewards.mean()), "reward_std": float(rewards.std()),
           "return": float(np.where(valid, steps["reward"], 0.0).sum(axis=0).mean())}
    for k in ("amplitude", "frequency", "power"):
        rec[k] = _mean(steps[k][ok])
    for k in ("k1", "k2", "M"):
        rec[k] = _mean(steps[k][valid])
    rec["sta_fraction"] = _mean(steps["sta"][valid].astype(float))
    for k, v in hb.items():
        rec[f"hb_{k}"] = _mean(np.asarray(v, dtype=float))
    rec.update(diverged=float(steps["diverged"].astype(bool).any(axis=0).mean()), n_episodes=n_episodes, seed=seed)
    # per episode (seed + e), in order: the paired verdicts of agents.verdicts rest on these
    rec["episode_rewards"] = [float(v) for v in rewards]
    return rec


def _search(seed: int, n_episodes: int, search: tuple[int, int] | None) -> tuple[int, int]:
    """``(seed, n_episodes)`` of a reference's search: the evaluation's own unless ``search`` is given."""
    return (int(seed), int(n_episodes)) if search is None else (int(search[0]), int(search[1]))


def evaluate_condition(policies: Mapping, condition: Mapping, env_kwargs: Mapping | None, n_episodes: int,
                       seed: int, protocol: str = "family", search: tuple[int, int] | None = None) -> list[dict]:
    """Records of every policy on one condition (the per-process worker; picklable arguments).
    ``search``: ``(seed, n_episodes)`` of the oracle's search, if not the evaluation's."""
    env_kwargs = dict(env_kwargs or {})
    seeds = [seed + e for e in range(n_episodes)]
    s_seed, s_n = _search(seed, n_episodes, search)
    out = []
    for name, policy in policies.items():
        policy = _resolve(policy)
        if hasattr(policy, "for_condition"):
            policy = policy.for_condition(condition, seed=s_seed, n_episodes=s_n, env_kwargs=env_kwargs,
                                          protocol=protocol)
        if hasattr(policy, "set_conditions"):
            policy.set_conditions(condition)
        family = _family(policy)
        kw = dict(env_kwargs)
        kw["observation"] = getattr(policy, "observation", None) or kw.get("observation", "full")
        controller, act = protocol_env(family, lambda obs: policy.predict(obs, deterministic=True)[0], protocol)
        steps = run_episodes(act, condition, controller=controller, env_kwargs=kw, seeds=seeds)
        out.append(_record(name, family, condition, steps, n_episodes, seed))
    return out


def evaluate_policies(policies: Mapping[str, object], conditions: Sequence[Mapping] | None = None, *,
                      env_kwargs: dict | None = None, n_episodes: int = 1, seed: int = 0, n_jobs: int = 1,
                      progress: bool = False, backend: str = "local", address: str | None = None,
                      executor=None, protocol: str = "family", search_seed: int | None = None,
                      search_episodes: int | None = None) -> list[dict]:
    """One record (:data:`RECORD_KEYS`) per (policy, condition), in condition-major order.

    Parameters
    ----------
    policies : mapping name -> predictor or path of a saved SB3 model
    conditions : sequence of mappings with ``mu``, ``Omega`` (``alpha`` default 1; ``phase``,
        ``sigma0`` pin those too). Default :func:`default_conditions`.
    env_kwargs : env arguments (``controller`` is set per policy; ``max_episode_steps`` allowed).
    n_episodes, seed : episodes per record; episode ``e`` uses seed ``seed + e`` for every policy.
    n_jobs, backend, address : where the tasks run (:func:`chatter_gym.execution.make_executor`):
        one task per condition, after one task per oracle search that is not cached yet (the
        driver writes the cache). Records are identical for every backend and ``n_jobs``.
    progress : tqdm bar over conditions.
    executor : an open :class:`chatter_gym.execution.Executor` to use instead (left open).
    protocol : "family" or "hybrid" (:data:`baselines.rollout.PROTOCOLS`): where a policy of family
        "sta" or "fosmc" is scored, in its family's env or (lifted) in the hybrid env.
    search_seed, search_episodes : the episodes ``search_seed + e`` (e < ``search_episodes``) the
        oracle is searched on (``prefetch``/``for_condition``); default the evaluation's own
        ``seed``/``n_episodes`` (the oracle is then fitted to the episodes it is scored on). Give
        seeds disjoint from the evaluation's to score it out of sample (:mod:`agents.verdicts`).
    """
    from chatter_gym.execution import make_executor

    if not policies:
        raise ValueError("policies must name at least one policy")
    check_int("n_episodes", n_episodes, 1)
    check_int("n_jobs", n_jobs, 1)
    check_protocol(protocol)
    search = None
    if search_seed is not None or search_episodes is not None:
        search = (check_int("search_seed", seed if search_seed is None else search_seed, 0),
                  check_int("search_episodes", n_episodes if search_episodes is None else search_episodes, 1))
    conds = [dict(c) for c in (default_conditions() if conditions is None else conditions)]
    for c in conds:
        if "mu" not in c or "Omega" not in c:
            raise ValueError(f"conditions: each must give mu and Omega, got {c!r}")
    pols = {str(k): _resolve(v) for k, v in policies.items()}
    ex = executor or make_executor(backend, n_jobs=min(int(n_jobs), len(conds)), address=address)
    bar = None
    try:
        for p in pols.values():
            if hasattr(p, "prefetch"):  # the oracle: its searches are tasks of their own
                s_seed, s_n = _search(seed, n_episodes, search)
                p.prefetch(conds, ex, seed=s_seed, n_episodes=s_n, env_kwargs=dict(env_kwargs or {}), protocol=protocol)
        if progress:
            from tqdm.auto import tqdm

            bar = tqdm(total=len(conds), desc="evaluate", unit="cond")
        args = [(pols, c, env_kwargs, int(n_episodes), int(seed), protocol, search) for c in conds]
        results = ex.map(evaluate_condition, args, on_result=lambda i, r: bar and bar.update())
    finally:
        if bar is not None:
            bar.close()
        if executor is None:
            ex.close()
    return [r for rs in results for r in rs]

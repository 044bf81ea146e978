r"""``oracle_table``: the simulation oracle searched on a grid of training conditions, refined, interpolated.

The non-learning, data-driven competitor of a learned schedule with the ``"full"`` observation.
The env's reward depends on the condition only through :math:`x = \mu\Delta/\delta = \mu\Omega`
(the gains are relative to the bounds, the decision interval to the chattering period), so the
table is one-dimensional: a list of *knots* :math:`(x, \text{family}, \text{action})`, each the
oracle (:func:`baselines.oracle.search_oracle`) at a condition inside the training ranges (alpha = 1),
searched on the table's own episode seeds (``seed`` + e, e < ``n_episodes``; not the evaluation's).

Interpolation in :math:`\ln x` between neighbouring knots: two STA knots, linear in the action
coordinates (which are log-gains); otherwise (two FOSMC knots, or families that differ) the nearer
knot's action, since a FOSMC gain between two good ones can sit past its cliff (below); outside
the knots, the end knot's. So the table is exact at its knots.

Knots. First the ``n_points`` log-spaced grid points (:func:`table_conditions`). Then the grid is
refined where the interpolation is not good enough: on each interval between knots, check points
at most ``check_step`` apart in :math:`\ln x` score the interpolated action against a pool of
candidates (the two knots' actions and both rules' designs there: ``mu_star_rule``,
``hb_reward_rule``) on the table's seeds; where the interpolated action loses to the pool's best
by more than ``tol`` (:data:`REFINE_TOL`), the worst check point becomes a knot (searched,
and its action the best of the oracle and the pool), and both halves are checked again, down to
knots ``min_step`` apart. Why: the reward of one constant action is not smooth in :math:`x`.
A FOSMC gain's reward rises with :math:`x` up to a cliff, where it falls by about 1.3 within
0.3 % in :math:`x` (:math:`m = 1.1` at :math:`x = 0.3305`; seed-independent), and the best gain
rides that edge; a 16-point grid (one point per factor 2.4 in :math:`x`) put 0.197 (STA) and
0.476 (FOSMC, :math:`m` above 1.1) around the window 0.23-0.33 where both rules' FOSMC
:math:`m = 1.1` scores 0.45-1.45, and the interpolation (either knot's action) scored -0.23 to
0.39 there. At a knot the action is at least each rule's design on the table's seeds (the oracle
and the pool hold both); between knots, within ``tol`` of them at every check point, or the
interval is narrower than ``min_step`` (``refinement`` records every check). The refinement is
cached beside the oracle's entries (``table-<key>.json``, the key hashing the grid's searches
and the refinement's parameters).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from chatter_gym.records import Field, Schema, read_json_record
from chatter_gym.validation import check_finite, check_int, jsonable

from .oracle import OracleBudget, compute_oracle, oracle_request, search_progress
from .oracle_cache import default_cache_dir, read_cached_oracle, write_cached_oracle
from .policies import ConstantActionPolicy, GainRulePolicy, MuStarRulePolicy, action_map_for
from .rollout import episode_rewards, protocol_env, run_episodes

__all__ = ["OracleTablePolicy", "table_conditions", "condition_at", "TABLE_SEED", "TABLE_EPISODES"]

DEFAULT_TABLE_POINTS = 16
#: Episode seed of the table's searches: not the held-out evaluation's seeds.
TABLE_SEED = 1000
#: Episodes of each of the table's searches and checks (``TABLE_SEED + e``): four, since on one
#: the searched FOSMC gains near the cliffs (module docstring) are chosen by that episode's luck
#: (a knot at x = 0.291 scored 2.15 on its episode, its neighbourhood 1.0 on the evaluation's).
TABLE_EPISODES = 4
#: Check points at most this far apart in ln x (about 5 % in x) ...
CHECK_STEP = 0.05
#: ... knots no closer than this (0.5 % in x) ...
MIN_STEP = 0.005
#: ... and the loss to the pool's best (reward per step) that makes a check point a knot: five of
#: the verdicts' tolerances (``agents.rules.TOLERANCE``), since candidates of one family differ by
#: 0.01-0.05 on a few episodes by their luck alone (at 0.01, on one episode, the study's ranges grew
#: 223 knots, most in the STA range below x = 0.2, in 1064 checks and 5 min).
REFINE_TOL = 0.05
#: Version of the refinement's cache key.
REFINE_VERSION = 3


def condition_at(x: float, mu_range, Omega_range) -> dict:
    r"""A condition (alpha = 1) with :math:`\mu\Omega = x`: :math:`\mu` at the geometric centre of its
    range where possible, else at the edge that keeps :math:`\Omega` inside its range."""
    (m0, m1), (o0, o1) = (tuple(map(float, r)) for r in (mu_range, Omega_range))
    Om = min(max(x / math.sqrt(m0 * m1), o0, x / m1), o1, x / m0)
    return {"mu": float(x / Om), "alpha": 1.0, "Omega": float(Om)}


def table_conditions(mu_range, Omega_range, n_points: int = DEFAULT_TABLE_POINTS, margin: float = 0.02) -> list[dict]:
    r"""``n_points`` conditions with log-spaced :math:`\mu\Omega` spanning the training ranges (shrunk
    by ``margin`` decades at each end), each with :math:`\mu`, :math:`\Omega` inside the ranges."""
    if isinstance(n_points, bool) or not isinstance(n_points, (int, np.integer)) or n_points < 2:
        raise ValueError(f"n_points must be an integer >= 2, got {n_points!r}")
    (m0, m1), (o0, o1) = (tuple(map(float, r)) for r in (mu_range, Omega_range))
    lo, hi = math.log10(m0 * o0) + margin, math.log10(m1 * o1) - margin
    if hi < lo:
        lo = hi = 0.5 * (lo + hi)
    return [condition_at(10.0 ** lx, mu_range, Omega_range) for lx in np.linspace(lo, hi, int(n_points))]


def _interpolate(knots: list[dict], lx: float) -> tuple[str, np.ndarray]:
    """``(family, action)`` of the knots (sorted by ``lx``) at ln x = ``lx`` (module docstring)."""
    g = [k["lx"] for k in knots]
    if lx <= g[0]:
        return knots[0]["controller"], np.asarray(knots[0]["action"], float)
    if lx >= g[-1]:
        return knots[-1]["controller"], np.asarray(knots[-1]["action"], float)
    j = int(np.searchsorted(g, lx, side="right")) - 1
    a, b = knots[j], knots[j + 1]
    t = (lx - g[j]) / (g[j + 1] - g[j])
    if a["controller"] != b["controller"] or a["controller"] == "fosmc":
        e = a if t < 0.5 else b
        return e["controller"], np.asarray(e["action"], float)
    return a["controller"], (1 - t) * np.asarray(a["action"], float) + t * np.asarray(b["action"], float)


def _refinement_path(key: str, cache_dir) -> Path:
    return Path(cache_dir or default_cache_dir()) / f"table-{key}.json"


def _knots_in_order(record: dict) -> str | None:
    """A complete refinement: knots, each of one family with its action's length, sorted in ln x."""
    knots = record["knots"]
    if not knots:
        return "field 'knots' is empty"
    for i, k in enumerate(knots):
        n = 2 if k["controller"] == "sta" else 1
        if len(k["action"]) != n:
            return f"field 'knots[{i}].action' must have {n} elements for controller {k['controller']!r}"
    lx = [k["lx"] for k in knots]
    return None if lx == sorted(lx) else "field 'knots' is out of order in lx"


_KNOT = Schema("refinement knot", {"controller": Field(str, choices=("sta", "fosmc")), "lx": Field(float),
                                   "x": Field(float), "action": Field(list, items=Field(float))})
#: One cached refinement of the table (``table-<key>.json``): its knots and the checks that made them.
REFINEMENT_SCHEMA = Schema("oracle_table refinement", {
    "key": Field(str), "knots": Field(list, items=Field(dict, fields=_KNOT)), "refinement": Field(list),
}, check=_knots_in_order)


def _read_refinement(key: str, cache_dir) -> dict | None:
    """The cached refinement of ``key`` (knots and checks), or None if absent or not a complete one
    (a bad file is a ``RuntimeWarning`` naming it, then recomputed and replaced: :data:`REFINEMENT_SCHEMA`)."""
    data = read_json_record(_refinement_path(key, cache_dir), REFINEMENT_SCHEMA, key=key, stacklevel=3)
    return None if data is None else {"knots": data["knots"], "refinement": data["refinement"]}


def _write_refinement(key: str, data: Mapping, cache_dir) -> None:
    """Store a refinement atomically beside the oracle's entries (a failure to write is a warning, not
    fatal; one :data:`REFINEMENT_SCHEMA` refuses is a ``RecordError``: the cache never stores what its
    reader would throw away)."""
    record = REFINEMENT_SCHEMA.validate(jsonable({"key": key, **data}), "refinement to write")
    path = _refinement_path(key, cache_dir)
    tmp = path.with_suffix(f".{os.getpid()}.tmp")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp.write_text(json.dumps(record, allow_nan=False))
        tmp.replace(path)
    except (OSError, ValueError) as e:
        warnings.warn(f"oracle_table: cannot write {path} ({e}); the refinement is not cached", RuntimeWarning,
                      stacklevel=3)
    finally:
        tmp.unlink(missing_ok=True)


def _positive(name: str, value) -> float:
    v = check_finite(name, value)
    if v <= 0:
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return v


class OracleTablePolicy(GainRulePolicy):
    """The refined, interpolated oracle table (module docstring); family ``hybrid``.

    Parameters
    ----------
    env_kwargs : mapping
        The env's arguments (action box, reward weights; ``mu_range``, ``Omega_range`` define the
        grid). ``max_episode_steps`` sets the searched episodes' length.
    n_points : int
        Grid size before refinement (>= 2; 16 by default).
    seed, n_episodes : int
        Episodes of each search and check (``seed + e``; :data:`TABLE_SEED`, :data:`TABLE_EPISODES`).
    budget, cache_dir, protocol :
        As for :func:`~baselines.oracle.search_oracle` (cached like the oracle, the refinement's
        knots too; ``protocol``: the evaluation's, :data:`~baselines.rollout.PROTOCOLS`).
    progress : bool
        While the searches not cached yet run (in the constructor): a line and a tqdm bar on stderr.
    refine : bool
        Refine the grid (module docstring); False: the grid alone (the table before issue 29).
    check_step, min_step, tol : float > 0
        The refinement's check spacing and least knot spacing in ln x, and its loss threshold.

    Attributes
    ----------
    conditions, entries : the grid's conditions and their searches.
    knots : list of dicts ``x, lx, condition, controller, action, reward, source`` ("grid" or
        "refined"; ``reward``: on the table's seeds at ``condition``).
    refinement : one dict per check (``x``, ``loss`` of the interpolated action to the pool's
        best, ``best``: the pool's best candidate, ``rewards``: candidate -> reward, ``knot``: it
        became one, ``unresolved``: it lost by more than ``tol`` but the knots were ``min_step`` apart).
    """

    needs_conditions = True

    def __init__(self, env_kwargs: Mapping | None = None, *, n_points: int = DEFAULT_TABLE_POINTS,
                 seed: int = TABLE_SEED, n_episodes: int = TABLE_EPISODES, budget: OracleBudget | None = None,
                 cache_dir=None, name: str = "oracle_table", protocol: str = "family", progress: bool = False,
                 refine: bool = True, check_step: float = CHECK_STEP, min_step: float = MIN_STEP,
                 tol: float = REFINE_TOL):
        self._env_kwargs = {k: v for k, v in dict(env_kwargs or {}).items() if k not in ("controller", "observation")}
        super().__init__(name, "hybrid", self._env_kwargs)
        from chatter_gym.envs.conditions import DEFAULT_RANGES

        self.seed, self.n_episodes = check_int("seed", seed, 0), check_int("n_episodes", n_episodes, 1)
        self.check_step, self.min_step = _positive("check_step", check_step), _positive("min_step", min_step)
        self.tol = _positive("tol", tol)
        if not isinstance(refine, (bool, np.bool_)):
            raise ValueError(f"refine must be True or False, got {refine!r}")
        self._budget, self._cache_dir, self._protocol = budget or OracleBudget(), cache_dir, protocol
        self._ranges = (self._env_kwargs.get("mu_range", DEFAULT_RANGES["mu"]),
                        self._env_kwargs.get("Omega_range", DEFAULT_RANGES["Omega"]))
        self.conditions = table_conditions(*self._ranges, n_points)
        self.entries = self._search(self.conditions, progress)
        self._maps = {f: action_map_for(f, self._env_kwargs) for f in ("sta", "fosmc")}
        from .model_based import HbRewardRulePolicy

        self._rules = {"mu_star_rule": MuStarRulePolicy("mu_star_rule", "amplitude", self._env_kwargs),
                       "hb_reward_rule": HbRewardRulePolicy("hb_reward_rule", self._env_kwargs)}
        self.knots = [self._knot(c, e, "grid") for c, e in zip(self.conditions, self.entries)]
        self.refinement: list[dict] = []
        if refine:
            key = self._refinement_key()
            cached = None if cache_dir is False else _read_refinement(key, cache_dir)
            if cached is None:
                self._refine()
                if cache_dir is not False:
                    _write_refinement(key, {"knots": self.knots, "refinement": self.refinement}, cache_dir)
            else:
                self.knots, self.refinement = cached["knots"], cached["refinement"]
        self.log_x = np.array([k["lx"] for k in self.knots])

    def _refinement_key(self) -> str:
        """Hash of what the refinement is a function of: the grid's searches (their keys hold the
        physics, the env arguments, the seeds, the budget, the protocol) and its own parameters."""
        payload = {"version": REFINE_VERSION, "grid": [e.get("key") for e in self.entries],
                   "entries": [[e["controller"], list(map(float, e["action"])), float(e["reward"])] for e in self.entries],
                   "check_step": self.check_step, "min_step": self.min_step, "tol": self.tol}
        return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()[:20]

    # -- searches -----------------------------------------------------------------------------
    def _search(self, conditions, progress) -> list[dict]:
        """:func:`~baselines.oracle.search_oracle` of every condition, in order."""
        cache_dir = self._cache_dir
        requests = [oracle_request(c, env_kwargs=self._env_kwargs, seed=self.seed, n_episodes=self.n_episodes,
                                   budget=self._budget, protocol=self._protocol) for c in conditions]
        entries = [None if cache_dir is False else read_cached_oracle(key, cache_dir) for key, _ in requests]
        n_todo = sum(e is None for e in entries)
        bar = search_progress(self.name, n_todo, len(entries), self._budget, cache_dir,
                              conditions="training conditions of the table") if progress else None
        try:
            for i, (key, payload) in enumerate(requests):
                if entries[i] is None:
                    entries[i] = compute_oracle(key, payload)
                    if cache_dir is not False:
                        write_cached_oracle(entries[i], cache_dir)
                    if bar is not None:
                        bar.update()
        finally:
            if bar is not None:
                bar.close()
        return entries

    @staticmethod
    def _knot(condition: Mapping, entry: Mapping, source: str) -> dict:
        c = {k: float(v) for k, v in dict(entry.get("condition", condition)).items()}  # as searched
        x = float(condition["mu"]) * float(condition["Omega"])
        return {"x": x, "lx": math.log(x), "condition": c, "controller": entry["controller"],
                "action": [float(v) for v in entry["action"]], "reward": float(entry["reward"]), "source": source}

    def _scores(self, condition: Mapping, candidates: dict[str, tuple[str, np.ndarray]]) -> dict[str, float]:
        """Mean reward per step of each candidate ``(family, action)`` on the table's seeds at
        ``condition``: one vector env per family (sub-env c*E + e: candidate c, episode e)."""
        seeds = [self.seed + e for e in range(self.n_episodes)]
        out: dict[str, float] = {}
        for family in ("sta", "fosmc"):
            names = [n for n, (f, _) in candidates.items() if f == family]
            if not names:
                continue
            acts = np.repeat(np.stack([np.clip(np.asarray(candidates[n][1], np.float32), -1, 1) for n in names]),
                             len(seeds), axis=0)
            controller, act = protocol_env(family, lambda obs, a=acts: a, self._protocol)
            steps = run_episodes(act, condition, controller=controller, env_kwargs=self._env_kwargs,
                                 seeds=seeds * len(names))
            r = episode_rewards(steps).reshape(len(names), len(seeds)).mean(axis=1)
            out.update({n: float(v) for n, v in zip(names, r)})
        return out

    def _check(self, knots: list[dict], j: int, lx: float) -> dict:
        """Score the interpolated action at ln x = ``lx`` (between knots j, j + 1) against the pool."""
        condition = condition_at(math.exp(lx), *self._ranges)
        left, right = knots[j], knots[j + 1]
        pool = {"table": _interpolate(knots, lx),
                "left": (left["controller"], np.asarray(left["action"], float)),
                "right": (right["controller"], np.asarray(right["action"], float))}
        for name, rule in self._rules.items():
            p = rule.for_condition(condition)
            pool[name] = (p.controller, np.asarray(p.action, float))
        rewards = self._scores(condition, pool)
        best = max(rewards, key=lambda n: (rewards[n], n == "table"))  # a tie keeps the table's own
        return {"x": math.exp(lx), "lx": lx, "condition": condition, "loss": rewards[best] - rewards["table"],
                "best": best, "rewards": rewards, "actions": {n: (f, [float(v) for v in a]) for n, (f, a) in pool.items()},
                "knot": False, "unresolved": False}

    def _refine(self) -> None:
        """Add knots where the interpolation loses to the pool (module docstring)."""
        knots = self.knots
        todo = list(range(len(knots) - 1))  # intervals (j, j + 1) to check, by left knot's index
        while todo:
            j = todo.pop()
            lo, hi = knots[j]["lx"], knots[j + 1]["lx"]
            n = max(4, math.ceil((hi - lo) / self.check_step))  # at least 1/4, 1/2, 3/4: each knot's side
            checks = [self._check(knots, j, lo + (hi - lo) * i / n) for i in range(1, n)]
            self.refinement.extend(checks)
            failing = [c for c in checks if c["loss"] > self.tol]
            room = [c for c in failing if min(c["lx"] - lo, hi - c["lx"]) >= self.min_step]
            if not room:
                for c in failing:
                    c["unresolved"] = True  # within min_step of a knot: the interval stays as it is
                continue
            worst = max(room, key=lambda c: c["loss"])
            worst["knot"] = True
            entry = self._search([worst["condition"]], False)[0]
            knot = self._knot(worst["condition"], entry, "refined")
            if worst["best"] != "table" and worst["rewards"][worst["best"]] > knot["reward"]:
                f, a = worst["actions"][worst["best"]]  # a pool candidate beats the search (not among its candidates)
                knot.update(controller=f, action=a, reward=worst["rewards"][worst["best"]], condition=worst["condition"])
            knots.insert(j + 1, knot)
            # the intervals right of j shift by one; check the two halves
            todo = [k + 1 if k > j else k for k in todo] + [j, j + 1]

    # -- the policy ---------------------------------------------------------------------------
    def family_action(self, x: float) -> tuple[str, np.ndarray]:
        r"""``(family, action in that family)`` at :math:`x = \mu\Delta/\delta`."""
        return _interpolate(self.knots, math.log(x))

    def gains(self, mu, delta, Delta):
        family, action = self.family_action(mu * Delta / delta)
        return self._maps[family].action_to_gains(action, delta, Delta)

    def for_condition(self, condition: Mapping, **evaluation: Any) -> ConstantActionPolicy:
        """The table's constant action at ``condition``, in the family it chooses."""
        # mu Delta / delta = mu Omega whatever alpha
        family, action = self.family_action(float(condition["mu"]) * float(condition["Omega"]))
        return ConstantActionPolicy(self.name, family, np.clip(action, -1, 1))

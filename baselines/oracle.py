r"""Simulation oracle: the constant gains that maximise the env's reward on one pinned condition.

The yardstick for any schedule: for a condition (and the seeds it is scored on) the oracle is the
best *constant* action over both families, STA :math:`(c_1, c_2)` and FOSMC :math:`m`, as measured
by the same episodes :func:`baselines.evaluate.evaluate_policies` runs (:func:`~baselines.rollout.run_episodes`).

Search (seeded, deterministic): (1) the constant baselines' actions (Levant, HB amplitude, HB power,
HB reward, FOSMC 1.1) and a coarse grid over the action box, evaluated in one batched vector env per family;
(2) bounded Nelder-Mead on :math:`(a_{c1}, a_{c2})` from the best STA point and a bounded scalar
search on :math:`a_m` around the best FOSMC point; (3) the best few points and the baselines
re-scored through exactly the evaluation path, the maximum kept. Because the baselines are among
the finalists, the oracle's reward is >= every constant baseline's on the seeds it was searched on
(by construction; tests/baselines/test_baselines_evaluate.py,
``test_records_have_the_schema_and_the_oracle_beats_every_baseline``). On other seeds it is only
near-optimal.

Results are cached as JSON per (condition, env arguments, seed, n_episodes, budget, protocol, and
:func:`physics_fingerprint`: the hash of every module that importing this one runs) in
``cache_dir``: argument, else ``$CHATTER_GYM_ORACLE_CACHE``, else ``runs/oracle_cache/`` in the cwd.
The search itself (:func:`compute_oracle`) touches no file, so it can run on any worker; the
cache is read and written by the driver (:meth:`OraclePolicy.prefetch`, docs/scale-out.md).
"""

from __future__ import annotations

import ast
import functools
import hashlib
import importlib.util
import json
import math
import time
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import minimize, minimize_scalar

from chatter_gym.numba_cache import imports_of, project_modules
from chatter_gym.params import FirstOrderSMC, SuperTwisting
from chatter_gym.validation import check_int
from chatter_gym.validation import jsonable as _jsonable

from .oracle_cache import default_cache_dir, read_cached_oracle, write_cached_oracle
from .policies import CONSTANT_BASELINES, ConstantActionPolicy, GainRulePolicy, constant_baselines
from .rollout import check_protocol, episode_rewards, protocol_env, run_episodes, split_env_kwargs

__all__ = ["OracleBudget", "OraclePolicy", "search_oracle", "oracle_request", "compute_oracle", "physics_fingerprint",
           "physics_closure"]

ORACLE_VERSION = 3  # 2: sta_hb_reward among the constant baselines; 3: the scoring protocol in the key
#: The project's top-level packages (as installed): the oracle's import closure is followed through them.
PROJECT_PACKAGES = ("chatter_gym", "baselines", "agents")
#: The module whose import closure is hashed into the cache key.
ORACLE_MODULE = "baselines.oracle"
#: Env arguments the search does not depend on, left out of the key: each candidate sets its own
#: family and absolute actions, and observes nothing (so a residual id shares the absolute id's entries).
_NOT_KEYED = ("controller", "actions", "observation", "render_mode")


def installed_modules(packages=PROJECT_PACKAGES) -> dict[str, Path]:
    """Dotted module name -> source file of every module of ``packages``, found where Python imports
    them from (:func:`importlib.util.find_spec`), so an installed copy hashes its own files."""
    out: dict[str, Path] = {}
    for pkg in packages:
        spec = importlib.util.find_spec(pkg)
        if spec is None or not spec.submodule_search_locations:
            continue
        for location in spec.submodule_search_locations:
            out.update(project_modules(Path(location).resolve().parent, [pkg]))
    return out


def _lazy_names(package: str, path: Path, modules) -> dict[str, str]:
    """``"package.Name"`` -> the module defining ``Name``, for a package that loads its names on first
    access (a module-level ``__getattr__``): read from the literal tables of its ``__init__`` (dict
    displays, comprehensions over a literal tuple, ``dict.fromkeys``), values relative (``"vector"``,
    ``".vector"``) or absolute (``"chatter_gym.params"``)."""
    tree = ast.parse(path.read_text(), str(path))
    if not any(isinstance(n, ast.FunctionDef) and n.name == "__getattr__" for n in tree.body):
        return {}
    pairs = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict):
            pairs += [(k, v) for k, v in zip(node.keys, node.values) if k is not None]
        elif isinstance(node, ast.DictComp):
            pairs += [(e, node.value) for g in node.generators if isinstance(g.iter, (ast.Tuple, ast.List))
                      for e in g.iter.elts]
        elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "fromkeys"
              and len(node.args) == 2 and isinstance(node.args[0], (ast.Tuple, ast.List))):
            pairs += [(e, node.args[1]) for e in node.args[0].elts]
    out = {}
    for k, v in pairs:
        if not (isinstance(k, ast.Constant) and isinstance(k.value, str)
                and isinstance(v, ast.Constant) and isinstance(v.value, str)):
            continue
        target = v.value
        for cand in ([package + target] if target.startswith(".") else [target, f"{package}.{target}"]):
            if cand in modules:
                out[f"{package}.{k.value}"] = cand
                break
    return out


def physics_closure(modules: Mapping[str, Path] | None = None, module: str = ORACLE_MODULE) -> dict[str, Path]:
    """Module name -> file of every module that importing ``module`` runs, sorted by name: its import
    closure (every import statement at any depth, as :func:`chatter_gym.numba_cache.import_graph` reads
    them) with each module's parent packages, whose ``__init__`` Python runs first. A name imported
    from a package that loads its names on first use (a module-level ``__getattr__``) counts as its
    defining module, read from the package's table. Only the modules reached are parsed (and the
    packages' ``__init__``). ``modules`` defaults to :func:`installed_modules`.

    >>> closure = physics_closure()
    >>> "chatter_gym.designs" in closure, "chatter_gym.envs.vector" in closure, "chatter_gym.sweep" in closure
    (True, True, False)
    """
    modules = dict(installed_modules() if modules is None else modules)
    if module not in modules:
        raise ValueError(f"module {module!r} is not among the {len(modules)} modules given")
    lazy: dict[str, str] = {}
    for pkg, path in modules.items():
        if Path(path).name == "__init__.py":
            try:
                lazy.update(_lazy_names(pkg, Path(path), modules))
            except (OSError, SyntaxError, UnicodeDecodeError):
                pass  # unreadable: if the closure reaches it, parsing it below says so
    names = set(modules) | set(lazy)
    seen, todo = {module}, [module]
    while todo:
        name = todo.pop()
        deps = {name.rpartition(".")[0]}
        for target, _, _ in imports_of(name, Path(modules[name]), names):
            target = lazy.get(target, target)
            while target and target not in modules:
                target = target.rpartition(".")[0]
            deps.add(target)
        for d in deps - seen:
            if d in modules:
                seen.add(d)
                todo.append(d)
    return {m: Path(modules[m]) for m in sorted(seen)}


def physics_fingerprint(modules: Mapping[str, Path] | None = None) -> str:
    """Hash of the oracle's import closure (:func:`physics_closure`): module names and file contents,
    sorted by name. Any change to a module the search runs (the simulator, the env, the designs that set
    the warm-up gains, the baselines, this file) or a new import in one of them gives a new key, so a
    cached oracle never outlives the code it was made with; a module outside the closure does not count.

    Computed once per process for the installed modules (the code a process runs is the code it
    imported); pass ``modules`` (name -> file) to hash another tree."""
    if modules is None:
        return _installed_fingerprint()
    h = hashlib.sha256()
    for name, path in physics_closure(modules).items():
        h.update(name.encode() + b"\0" + Path(path).read_bytes() + b"\0")
    return h.hexdigest()[:16]


@functools.lru_cache(maxsize=1)
def _installed_fingerprint() -> str:
    return physics_fingerprint(installed_modules())


@dataclass(frozen=True)
class OracleBudget:
    """Search effort: ``grid`` x ``grid`` STA and ``fosmc_grid`` FOSMC start points, then at most
    ``maxfev`` Nelder-Mead and ``fosmc_maxfev`` scalar evaluations; ``finalists`` re-scored."""

    grid: int = 7
    fosmc_grid: int = 9
    maxfev: int = 60
    fosmc_maxfev: int = 16
    finalists: int = 3

    def __post_init__(self) -> None:
        for k, lo in (("grid", 2), ("fosmc_grid", 2), ("maxfev", 0), ("fosmc_maxfev", 0), ("finalists", 1)):
            check_int(k, getattr(self, k), lo)


def _pins(condition: Mapping) -> dict:
    keys = ("mu", "alpha", "Omega", "phase", "sigma0")
    c = {k: float(condition[k]) for k in keys if k in condition}
    c.setdefault("alpha", 1.0)
    return c


class _Scorer:
    """Rewards of constant actions of one family on the condition (memoised, counted), scored
    under the evaluation's ``protocol`` (:data:`~baselines.rollout.PROTOCOLS`)."""

    def __init__(self, condition, env_kwargs, seeds, protocol: str = "family"):
        self.condition, self.env_kwargs, self.seeds = condition, env_kwargs, seeds
        self.protocol = protocol
        self.seen: dict[tuple, float] = {}

    def _run(self, family: str, actions: np.ndarray, seeds: list[int]) -> dict:
        controller, act = protocol_env(family, lambda obs: actions, self.protocol)
        return run_episodes(act, self.condition, controller=controller, env_kwargs=self.env_kwargs, seeds=seeds)

    def batch(self, family: str, actions: np.ndarray) -> np.ndarray:
        """Many candidates in one vector env (sub-env c*E + e: candidate c, seed e)."""
        acts = np.asarray(actions, np.float32)
        E = len(self.seeds)
        tiled = np.repeat(acts, E, axis=0)
        steps = self._run(family, tiled, [s for _ in acts for s in self.seeds])
        r = episode_rewards(steps).reshape(len(acts), E).mean(axis=1)
        for a, v in zip(acts, r):
            self.seen.setdefault((family, tuple(a.tolist())), float(v))
        return r

    def exact(self, family: str, action) -> float:
        """One candidate through exactly the evaluation path (an env of E sub-envs)."""
        a = np.clip(np.asarray(action, np.float32).ravel(), -1, 1)
        key = (family, tuple(a.tolist()))
        steps = self._run(family, np.tile(a, (len(self.seeds), 1)), list(self.seeds))
        self.seen[key] = v = float(episode_rewards(steps).mean())
        return v

    def __call__(self, family: str, action) -> float:
        a = np.clip(np.asarray(action, np.float32).ravel(), -1, 1)
        key = (family, tuple(a.tolist()))
        return self.seen[key] if key in self.seen else self.exact(family, a)


def _search(condition: dict, env_kwargs: dict, seeds: list[int], budget: OracleBudget,
            protocol: str = "family") -> dict:
    sc = _Scorer(condition, env_kwargs, seeds, protocol)
    base = constant_baselines(env_kwargs)
    base_acts = {k: (base[k].controller, base[k].predict(np.zeros(3))[0]) for k in CONSTANT_BASELINES}
    # (1) start points, baselines first
    g = np.linspace(-1.0, 1.0, budget.grid)
    sta_pts = np.vstack([a for f, a in base_acts.values() if f == "sta"] + [np.array(np.meshgrid(g, g)).reshape(2, -1).T])
    fos_pts = np.vstack([a for f, a in base_acts.values() if f == "fosmc"]
                        + [np.linspace(-1.0, 1.0, budget.fosmc_grid)[:, None]])
    r_sta, r_fos = sc.batch("sta", sta_pts), sc.batch("fosmc", fos_pts)
    # (2) local refinement from the best start point of each family
    x0 = sta_pts[int(np.argmax(r_sta))]
    if budget.maxfev > 0:
        h = 2.0 / (budget.grid - 1)
        simplex = np.array([x0, x0 + [h, 0], x0 + [0, h]])
        simplex = np.where(simplex > 1, simplex - 2 * h, simplex)
        minimize(lambda x: -sc("sta", x), x0, method="Nelder-Mead", bounds=[(-1, 1), (-1, 1)],
                 options={"maxfev": budget.maxfev, "initial_simplex": simplex, "xatol": 1e-3, "fatol": 1e-4})
    m0 = float(fos_pts[int(np.argmax(r_fos)), 0])
    if budget.fosmc_maxfev > 0:
        h = 2.0 / (budget.fosmc_grid - 1)
        minimize_scalar(lambda x: -sc("fosmc", [x]), bounds=(max(-1.0, m0 - h), min(1.0, m0 + h)), method="bounded",
                        options={"maxiter": budget.fosmc_maxfev, "xatol": 1e-3})
    # (3) finalists and baselines, re-scored exactly as the evaluation scores them
    ranked = sorted(sc.seen.items(), key=lambda kv: -kv[1])[:budget.finalists]
    finals = [(f, np.asarray(a, np.float32)) for (f, a), _ in ranked] + list(base_acts.values())
    scores = [sc.exact(f, a) for f, a in finals]
    base_scores = dict(zip(base_acts, scores[len(ranked):]))
    best = int(np.argmax(scores))  # first maximum: a baseline ties only if it is the best
    family, action = finals[best]
    amap = base["sta_classical" if family == "sta" else "fosmc"].action_map
    coef = amap.coefficients(action)
    return {"controller": family, "action": [float(v) for v in action], "reward": float(scores[best]),
            "c1": float(coef["c1"]) if family == "sta" else None, "c2": float(coef["c2"]) if family == "sta" else None,
            "m": float(coef["m"]) if family == "fosmc" else None, "baseline_rewards": base_scores,
            "n_evaluations": len(sc.seen)}


def oracle_request(condition: Mapping, *, env_kwargs: Mapping | None = None, seed: int = 0, n_episodes: int = 1,
                   budget: OracleBudget | None = None, protocol: str = "family") -> tuple[str, dict]:
    """``(key, payload)`` of one oracle search: the cache key and everything it is a function of."""
    budget = budget or OracleBudget()
    if "mu" not in condition or "Omega" not in condition:
        raise ValueError(f"condition must pin mu and Omega, got {dict(condition)!r}")
    kw = {k: v for k, v in dict(env_kwargs or {}).items() if k not in _NOT_KEYED}
    split_env_kwargs(kw)  # validates max_episode_steps early
    pins = _pins(condition)
    payload = _jsonable({"version": ORACLE_VERSION, "physics": physics_fingerprint(),
                         "condition": {k: float(f"{v:.10g}") for k, v in pins.items()},
                         "env_kwargs": kw, "seed": int(seed), "n_episodes": int(n_episodes), "budget": asdict(budget),
                         "protocol": check_protocol(protocol)})
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()[:20], payload


def compute_oracle(key: str, payload: Mapping) -> dict:
    """The search of :func:`oracle_request`'s payload (pure: a task on any worker; no file access)."""
    t0 = time.perf_counter()
    res = _search(dict(payload["condition"]), dict(payload["env_kwargs"]),
                  [int(payload["seed"]) + e for e in range(int(payload["n_episodes"]))],
                  OracleBudget(**payload["budget"]), payload.get("protocol", "family"))
    return {"key": key, **payload, **res, "seconds": round(time.perf_counter() - t0, 3)}


def search_oracle(condition: Mapping, *, env_kwargs: Mapping | None = None, seed: int = 0, n_episodes: int = 1,
                  budget: OracleBudget | None = None, cache_dir=None, refresh: bool = False,
                  protocol: str = "family") -> dict:
    """The oracle's constant action on ``condition`` (cached JSON; see the module docstring).

    Returns a dict with ``controller`` ("sta"/"fosmc"), ``action``, ``reward`` (mean reward per
    step over episodes ``seed + e``), ``c1``/``c2`` or ``m``, ``baseline_rewards``, ``key``.
    ``cache_dir=False`` disables the disk cache; ``refresh`` recomputes; ``protocol``: where a
    candidate is scored (:data:`~baselines.rollout.PROTOCOLS`, as the evaluation will score it)."""
    key, payload = oracle_request(condition, env_kwargs=env_kwargs, seed=seed, n_episodes=n_episodes, budget=budget,
                                  protocol=protocol)
    if cache_dir is not False and not refresh:
        data = read_cached_oracle(key, cache_dir)
        if data is not None:
            return data
    data = compute_oracle(key, payload)
    if cache_dir is not False:
        write_cached_oracle(data, cache_dir)
    return data


def search_progress(desc: str, n_todo: int, n_conditions: int, budget: OracleBudget, cache_dir, *,
                    conditions: str = "conditions"):
    """A line saying how many oracle searches run and a tqdm bar over them, both on stderr, for
    ``n_todo`` searches of ``n_conditions`` ``conditions``; None, and nothing said, if ``n_todo`` is 0."""
    if not n_todo:
        return None
    import sys

    from tqdm.auto import tqdm

    where = "not cached" if cache_dir is False else f"cached in {cache_dir or default_cache_dir()}"
    b = budget  # start points, then the local searches, then the finalists and baselines re-scored
    most = b.grid ** 2 + b.fosmc_grid + b.maxfev + b.fosmc_maxfev + b.finalists + 2 * len(CONSTANT_BASELINES)
    print(f"[{desc}] searching the best constant gains on {n_todo} of {n_conditions} {conditions} (up to {most} "
          f"candidates simulated on each; {where} for later runs)", file=sys.stderr, flush=True)
    return tqdm(total=n_todo, desc=desc, unit="cond", file=sys.stderr)


class OraclePolicy(GainRulePolicy):
    """The oracle as a predictor (family ``hybrid``: either choice can be applied).

    In :func:`~baselines.evaluate.evaluate_policies` it acts through :meth:`for_condition`, searched
    on the evaluation's own seeds and scored in the chosen family's env. As a plain predictor it
    decodes the condition from a ``"full"`` observation (rounded to 6 digits; or the condition
    given to :meth:`set_conditions`), searches it with ``seed``/``n_episodes`` (cached) and returns
    the hybrid action; in a hybrid env a FOSMC choice then starts after an STA warm-up, so its
    reward can differ slightly from the searched one.
    """

    needs_conditions = True

    def __init__(self, env_kwargs: Mapping | None = None, *, cache_dir=None, seed: int = 0, n_episodes: int = 1,
                 budget: OracleBudget | None = None, name: str = "oracle", progress: bool = False):
        self._env_kwargs = {k: v for k, v in dict(env_kwargs or {}).items() if k != "controller"}
        super().__init__(name, "hybrid", self._env_kwargs)
        self.cache_dir, self.seed, self.n_episodes = cache_dir, int(seed), int(n_episodes)
        self.progress = bool(progress)  # prefetch: a line and a bar on stderr while it searches
        self.budget = budget or OracleBudget()
        self._memo: dict[str, dict] = {}  # by cache key; pickled with the policy (see prefetch)

    def _request(self, condition: Mapping, seed, n_episodes, env_kwargs, protocol="family") -> tuple:
        kw = self._env_kwargs if env_kwargs is None else {k: v for k, v in env_kwargs.items() if k != "controller"}
        s = self.seed if seed is None else int(seed)
        n = self.n_episodes if n_episodes is None else int(n_episodes)
        return oracle_request(condition, env_kwargs=kw, seed=s, n_episodes=n, budget=self.budget, protocol=protocol)

    def result(self, condition: Mapping, *, seed: int | None = None, n_episodes: int | None = None,
               env_kwargs: Mapping | None = None, protocol: str = "family") -> dict:
        """:func:`search_oracle` of ``condition`` (memoised in the policy, cached on disk)."""
        key, payload = self._request(condition, seed, n_episodes, env_kwargs, protocol)
        if key not in self._memo:
            data = None if self.cache_dir is False else read_cached_oracle(key, self.cache_dir)
            if data is None:
                data = compute_oracle(key, payload)
                if self.cache_dir is not False:
                    write_cached_oracle(data, self.cache_dir)
            self._memo[key] = data
        return self._memo[key]

    def prefetch(self, conditions, executor, *, seed: int | None = None, n_episodes: int | None = None,
                 env_kwargs: Mapping | None = None, protocol: str = "family") -> int:
        """Search every condition not cached yet as one task each on ``executor``
        (:mod:`chatter_gym.execution`); this process (the driver) writes the cache and keeps the
        results in the policy, which carries them to the evaluation's workers when pickled, so
        workers never need the cache directory. Returns the number of searches run. With
        ``progress`` (the policy's attribute), a line saying how many searches run and a tqdm bar
        over them go to stderr."""
        todo: dict[str, dict] = {}
        for c in conditions:
            key, payload = self._request(c, seed, n_episodes, env_kwargs, protocol)
            if key in self._memo or key in todo:
                continue
            data = None if self.cache_dir is False else read_cached_oracle(key, self.cache_dir)
            if data is None:
                todo[key] = payload
            else:
                self._memo[key] = data
        bar = self._progress_bar(len(todo), len(conditions))
        try:
            for _, data in executor.imap_unordered(compute_oracle, list(todo.items())):
                if self.cache_dir is not False:
                    write_cached_oracle(data, self.cache_dir)
                self._memo[data["key"]] = data
                if bar is not None:
                    bar.update()
        finally:
            if bar is not None:
                bar.close()
        return len(todo)

    def _progress_bar(self, n_todo: int, n_conditions: int):
        if not self.progress:
            return None
        return search_progress("oracle", n_todo, n_conditions, self.budget, self.cache_dir)

    def for_condition(self, condition: Mapping, **evaluation: Any) -> ConstantActionPolicy:
        r = self.result(condition, **evaluation)
        return ConstantActionPolicy(self.name, r["controller"], r["action"])

    def gains(self, mu: float, delta: float, Delta: float):
        r6 = lambda x: float(f"{x:.6g}")  # noqa: E731 - float32 observations decode to ~1e-7
        r = self.result({"mu": r6(mu), "alpha": r6(delta), "Omega": r6(Delta / delta)})
        if r["controller"] == "sta":
            return SuperTwisting(r["c1"] * math.sqrt(Delta), r["c2"] * Delta)
        return FirstOrderSMC(r["m"] * delta)


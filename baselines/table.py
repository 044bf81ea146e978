r"""``oracle_table``: the simulation oracle searched once on a grid of training conditions, interpolated.

The non-learning, data-driven competitor of a learned schedule with the ``"full"`` observation.
The env's reward depends on the condition only through :math:`x = \mu\Delta/\delta = \mu\Omega`
(the gains are relative to the bounds, the decision interval to the chattering period), so the
table is one-dimensional: the oracle (:func:`baselines.oracle.search_oracle`) at ``n_points``
log-spaced :math:`x` inside the training ranges (each realised as a condition inside the ranges,
alpha = 1), searched on its own episode seeds (``seed``, not the evaluation's).

Interpolation in :math:`\ln x`: between two grid points of the same family, linear in the action
coordinates (which are log-gains); between points of different families, the nearer point's
action; outside the grid, the end point's. So the table is exact at its grid points.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from .oracle import OracleBudget, compute_oracle, oracle_request, search_progress
from .oracle_cache import read_cached_oracle, write_cached_oracle
from .policies import ConstantActionPolicy, GainRulePolicy, action_map_for

__all__ = ["OracleTablePolicy", "table_conditions"]

DEFAULT_TABLE_POINTS = 16
#: Episode seed of the table's searches: not the held-out evaluation's seed (0).
TABLE_SEED = 1000


def table_conditions(mu_range, Omega_range, n_points: int = DEFAULT_TABLE_POINTS, margin: float = 0.02) -> list[dict]:
    r"""``n_points`` conditions with log-spaced :math:`\mu\Omega` spanning the training ranges (shrunk
    by ``margin`` decades at each end), each with :math:`\mu`, :math:`\Omega` inside the ranges."""
    if isinstance(n_points, bool) or not isinstance(n_points, (int, np.integer)) or n_points < 2:
        raise ValueError(f"n_points must be an integer >= 2, got {n_points!r}")
    (m0, m1), (o0, o1) = (tuple(map(float, r)) for r in (mu_range, Omega_range))
    lo, hi = math.log10(m0 * o0) + margin, math.log10(m1 * o1) - margin
    if hi < lo:
        lo = hi = 0.5 * (lo + hi)
    out = []
    for lx in np.linspace(lo, hi, int(n_points)):
        x = 10.0 ** lx
        # mu at its geometric centre where possible, else at the edge that keeps Omega inside
        Om = min(max(x / math.sqrt(m0 * m1), o0, x / m1), o1, x / m0)
        out.append({"mu": float(x / Om), "alpha": 1.0, "Omega": float(Om)})
    return out


class OracleTablePolicy(GainRulePolicy):
    """The interpolated oracle table (module docstring); family ``hybrid``.

    Parameters
    ----------
    env_kwargs : mapping
        The env's arguments (action box, reward weights; ``mu_range``, ``Omega_range`` define the
        grid). ``max_episode_steps`` sets the searched episodes' length.
    n_points : int
        Grid size (>= 2; 16 by default).
    seed, n_episodes : int
        Episodes of each search (``seed + e``).
    budget, cache_dir, protocol :
        As for :func:`~baselines.oracle.search_oracle` (cached like the oracle; ``protocol``: the
        evaluation's, :data:`~baselines.rollout.PROTOCOLS`).
    progress : bool
        While the searches not cached yet run (in the constructor): a line and a tqdm bar on stderr.
    """

    needs_conditions = True

    def __init__(self, env_kwargs: Mapping | None = None, *, n_points: int = DEFAULT_TABLE_POINTS,
                 seed: int = TABLE_SEED, n_episodes: int = 1, budget: OracleBudget | None = None, cache_dir=None,
                 name: str = "oracle_table", protocol: str = "family", progress: bool = False):
        self._env_kwargs = {k: v for k, v in dict(env_kwargs or {}).items() if k not in ("controller", "observation")}
        super().__init__(name, "hybrid", self._env_kwargs)
        from chatter_gym.envs.conditions import DEFAULT_RANGES

        self.conditions = table_conditions(self._env_kwargs.get("mu_range", DEFAULT_RANGES["mu"]),
                                           self._env_kwargs.get("Omega_range", DEFAULT_RANGES["Omega"]), n_points)
        self.entries = self._search(seed, n_episodes, budget or OracleBudget(), cache_dir, protocol, progress)
        self.log_x = np.array([math.log(c["mu"] * c["Omega"]) for c in self.conditions])
        self._maps = {f: action_map_for(f, self._env_kwargs) for f in ("sta", "fosmc")}

    def _search(self, seed, n_episodes, budget, cache_dir, protocol, progress) -> list[dict]:
        """:func:`~baselines.oracle.search_oracle` of every grid condition, in order."""
        requests = [oracle_request(c, env_kwargs=self._env_kwargs, seed=seed, n_episodes=n_episodes, budget=budget,
                                   protocol=protocol) for c in self.conditions]
        entries = [None if cache_dir is False else read_cached_oracle(key, cache_dir) for key, _ in requests]
        n_todo = sum(e is None for e in entries)
        bar = search_progress(self.name, n_todo, len(entries), budget, cache_dir,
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

    def family_action(self, x: float) -> tuple[str, np.ndarray]:
        r"""``(family, action in that family)`` at :math:`x = \mu\Delta/\delta`."""
        lx, g = math.log(x), self.log_x
        if lx <= g[0]:
            e = self.entries[0]
            return e["controller"], np.asarray(e["action"], float)
        if lx >= g[-1]:
            e = self.entries[-1]
            return e["controller"], np.asarray(e["action"], float)
        j = int(np.searchsorted(g, lx, side="right")) - 1
        a, b = self.entries[j], self.entries[j + 1]
        t = (lx - g[j]) / (g[j + 1] - g[j])
        if a["controller"] != b["controller"]:
            e = a if t < 0.5 else b
            return e["controller"], np.asarray(e["action"], float)
        return a["controller"], (1 - t) * np.asarray(a["action"], float) + t * np.asarray(b["action"], float)

    def gains(self, mu, delta, Delta):
        family, action = self.family_action(mu * Delta / delta)
        return self._maps[family].action_to_gains(action, delta, Delta)

    def for_condition(self, condition: Mapping, **evaluation: Any) -> ConstantActionPolicy:
        """The table's constant action at ``condition``, in the family it chooses."""
        # mu Delta / delta = mu Omega whatever alpha
        family, action = self.family_action(float(condition["mu"]) * float(condition["Omega"]))
        return ConstantActionPolicy(self.name, family, np.clip(action, -1, 1))

"""The ulp probe of the paired scoring: a report rescored with every action-map coefficient one ulp away.

Another CPU can give the action map's ``exp`` another last bit (:mod:`agents.provenance`), and the
kernel then integrates from gains one ulp apart. This probe makes that change on one machine:
inside :func:`shifted_maps`, both action maps (:class:`chatter_gym.envs.spaces.ActionMap`, the
absolute one, and :class:`chatter_gym.envs.residual.ResidualActionMap`) return every coefficient
``c1, c2, m`` moved by ``ulps`` ulps (``numpy.nextafter``), so every gain the kernel receives (each
policy's: the learned schedule's, the rules', the oracle's and the table's) moves by about one ulp
too, once: the residual map's record of the rule's coefficients (its zero action) stays exact, so the
zero residual action and the rule it reproduces still apply the same gains, bit for bit. The family
choice (``sta``) is not a coefficient and does not move.

:func:`probe_report` rescores a paired report's learned schedule and the references of its verdicts
on the same conditions and episode seeds under the shift (the oracle's action read from its cache,
not searched again). :func:`agents.verdicts.undecided` then marks every cell whose verdict class
differs between the report and any probe: such a verdict is decided by the platform's last bits,
not by the schedules, and :func:`agents.aggregate.verdict_stats` counts it in no class.
"""

from __future__ import annotations

from collections.abc import Mapping
from contextlib import contextmanager
from pathlib import Path

import numpy as np

__all__ = ["PROBES", "shifted_maps", "probe_report"]

#: probe name -> ulps of the shift of every action-map coefficient
PROBES = {"ulp_up": 1, "ulp_down": -1}


@contextmanager
def shifted_maps(ulps: int):
    """Inside, both action maps return every coefficient ``ulps`` ulps away (up if positive).

    >>> from chatter_gym.envs.spaces import ActionMap
    >>> a = np.array([0.5, 0.1, -0.2, 0.3])
    >>> c0 = ActionMap("hybrid").coefficients(a)["c1"]
    >>> with shifted_maps(1):
    ...     c1 = ActionMap("hybrid").coefficients(a)["c1"]
    >>> bool(c1 == np.nextafter(c0, np.inf))
    True
    """
    if isinstance(ulps, bool) or not isinstance(ulps, (int, np.integer)) or ulps == 0:
        raise ValueError(f"ulps must be a nonzero integer, got {ulps!r}")
    from chatter_gym.envs.residual import ResidualActionMap
    from chatter_gym.envs.spaces import ActionMap

    originals = {cls: cls.__dict__["coefficients"] for cls in (ActionMap, ResidualActionMap)}
    as_applied = ResidualActionMap.__dict__["_as_applied"]
    toward = np.inf if ulps > 0 else -np.inf
    on = [True]

    def wrap(method):
        def shifted(self, *args, **kwargs):
            c = dict(method(self, *args, **kwargs))
            if on[0]:
                for k in ("c1", "c2", "m"):
                    v = np.asarray(c[k], dtype=float)
                    for _ in range(abs(int(ulps))):
                        v = np.nextafter(v, toward)
                    c[k] = v
            return c
        shifted.__doc__ = method.__doc__
        return shifted

    def unshifted_rule(self, *args, **kwargs):
        # the residual map's own record of the rule's coefficients (its zero action) is not a gain
        # the kernel receives: kept exact, so that a residual coefficient moves once, as an absolute one
        on[0] = False
        try:
            return as_applied(self, *args, **kwargs)
        finally:
            on[0] = True

    for cls, m in originals.items():
        cls.coefficients = wrap(m)
    ResidualActionMap._as_applied = unshifted_rule
    try:
        yield
    finally:
        for cls, m in originals.items():
            cls.coefficients = m
        ResidualActionMap._as_applied = as_applied


def probe_report(run: str | Path, base: Mapping, ulps: int, *, cache_dir=None) -> dict:
    """The learned schedule and the verdicts' references of ``base`` (a paired report of the run
    directory ``run``) rescored on its conditions and episode seeds inside :func:`shifted_maps`.

    The oracle is searched on ``base``'s search seeds as before (read from the cache the report's
    scoring wrote, ``cache_dir``), so only the ulp shift differs; a ``base`` scored by other physics
    code (its ``physics`` fingerprint) is refused, since its oracle would be searched again. Returns a report with the
    ``conditions`` rows of :func:`agents.compare.table_by_condition` and ``probe_ulps``."""
    from baselines.evaluate import evaluate_policies
    from chatter_gym.envs.registration import EPISODE_STEPS

    from .compare import VERDICT_REFERENCES, comparison_policies, table_by_condition
    from .rundir import check_run

    if base.get("scoring") != "paired":
        raise ValueError(f"base: the probe rescores a paired report, got scoring {base.get('scoring', 'legacy')!r}")
    from baselines.oracle import physics_fingerprint

    if base.get("physics") != physics_fingerprint():
        # the oracle's cache key holds the physics: another code would search it again, under the shift
        raise ValueError(f"base: scored by other physics code ({base.get('physics')!r}, this tree's is "
                         f"{physics_fingerprint()!r}); rescore it, then probe it with the same code")
    run = Path(run)
    cfg = check_run(run)
    kw = {**base["env_kwargs"], "max_episode_steps": cfg.get("compare_episode_steps", EPISODE_STEPS)}
    names = set(base["conditions"][0]["policies"])
    pols = comparison_policies(str(run / "model.zip"), kw, oracle="oracle" in names, table="oracle_table" in names,
                               cache_dir=cache_dir, protocol=base["protocol"])
    pols = {n: p for n, p in pols.items() if n == "learned" or n in VERDICT_REFERENCES}
    conds = [{k: r[k] for k in ("set", "mu", "alpha", "Omega")} for r in base["conditions"]]
    with shifted_maps(ulps):
        recs = evaluate_policies(pols, conds, env_kwargs=kw, n_episodes=base["n_episodes"], seed=base["seed"],
                                 protocol=base["protocol"], search_seed=base["search_seed"],
                                 search_episodes=base["search_episodes"])
    return {"model": str(run), "probe_ulps": int(ulps), "scoring": "paired", "env_kwargs": base["env_kwargs"],
            "seed": base["seed"], "n_episodes": base["n_episodes"], "conditions": table_by_condition(recs)}

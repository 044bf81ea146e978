r"""How noisy setting A's training reward is at small :math:`\mu\Omega`, and what sets the noise.

``ChatteringResidual-v0`` at a pinned condition (alpha = 1), ``--episodes`` episode seeds of
``--steps`` decisions (a training episode's length), two constant actions: the zero action
(``hb_reward_rule``'s :math:`c_1` = 1.737) and STA at :math:`c_1` = ``--c1``. For each, the
median over the decisions of the reward's std across episodes, with the disturbance phase drawn
per episode (as in training) and pinned (``phase`` = 0.3); and the difference of the two actions'
mean rewards. A std far above the difference is noise a policy gradient must average out; if
pinning the phase removes it, a critic that sees the phase can remove it from the advantages
(:mod:`agents.asymmetric`).

::

    python -m studies.learned_schedules.reward_noise [--episodes 12] [--steps 10] [--c1 2.0]
"""

from __future__ import annotations

import argparse
import math

import numpy as np

__all__ = ["reward_noise", "DEFAULT_CONDITIONS", "main"]

#: (mu, Omega) at mu*Omega = 6.1e-4 and 1.7e-3 (the validation set's) and 0.06 (the held-out grid's)
DEFAULT_CONDITIONS = ((6.1e-4 / 0.7, 0.7), (1.7e-3 / 0.7, 0.7), (0.015, 4.0))


def _rewards(action, mu, Omega, seeds, steps, phase) -> np.ndarray:
    """Rewards ``(steps, episodes)`` of the constant ``action`` (the evaluation's rollout)."""
    from baselines.rollout import run_episodes
    from chatter_gym.envs.registration import RESIDUAL_ENV_ID, env_kwargs_of

    cond = {"mu": mu, "alpha": 1.0, "Omega": Omega, **({} if phase is None else {"phase": phase})}
    kw = {**env_kwargs_of(RESIDUAL_ENV_ID, {}), "max_episode_steps": steps}
    return run_episodes(lambda obs: np.tile(action, (len(obs), 1)), cond, controller="residual",
                        env_kwargs=kw, seeds=list(seeds))["reward"]


def _action_map():
    """ChatteringResidual-v0's action map (its rule's c1 is hb_reward_rule's)."""
    from chatter_gym.envs.config import EnvConfig
    from chatter_gym.envs.registration import RESIDUAL_ENV_ID, env_kwargs_of

    return EnvConfig(**env_kwargs_of(RESIDUAL_ENV_ID, {})).action_map


def reward_noise(conditions=DEFAULT_CONDITIONS, *, episodes: int = 12, steps: int = 10, c1: float = 2.0,
                 phase: float = 0.3) -> list[dict]:
    """One row per (mu, Omega): ``x``, ``std_free``, ``std_pinned`` (zero action), ``difference``
    (mean reward at ``c1`` minus the zero action's, phase drawn), ``std_free_c1`` (module docstring)."""
    from chatter_gym.designs import K2_FACTOR
    from chatter_gym.params import SuperTwisting

    amap = _action_map()
    seeds = list(range(100, 100 + int(episodes)))
    zero = np.zeros(amap.dim, np.float32)
    rows = []
    for mu, Omega in conditions:
        sta = amap.gains_to_action(SuperTwisting(c1 * math.sqrt(Omega), K2_FACTOR * Omega), 1.0, Omega, rule_sta=True)
        free, pinned = _rewards(zero, mu, Omega, seeds, steps, None), _rewards(zero, mu, Omega, seeds, steps, phase)
        other = _rewards(sta, mu, Omega, seeds, steps, None)
        rows.append({"x": mu * Omega, "mu": mu, "Omega": Omega, "std_free": float(np.median(free.std(axis=1))),
                     "std_pinned": float(np.median(pinned.std(axis=1))), "std_free_c1": float(np.median(other.std(axis=1))),
                     "difference": float(other.mean() - free.mean())})
    return rows


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m studies.learned_schedules.reward_noise", description=__doc__.split("\n\n")[0])
    p.add_argument("--episodes", type=int, default=12)
    p.add_argument("--steps", type=int, default=10)
    p.add_argument("--c1", type=float, default=2.0)
    args = p.parse_args(argv)
    rule = f"{_action_map().rule_c1:.3f}"
    print(f"| mu*Omega | reward std, phase drawn (c1 {rule} / {args.c1}) | std, phase pinned | "
          f"mean reward, c1 {args.c1} - {rule} |")
    print("|---|---|---|---|")
    for r in reward_noise(episodes=args.episodes, steps=args.steps, c1=args.c1):
        print(f"| {r['x']:.3g} | {r['std_free']:.3f} / {r['std_free_c1']:.3f} | {r['std_pinned']:.3f} | "
              f"{r['difference']:+.3f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

r"""Where ``hb_identify`` goes wrong in setting B, and what a learned residual would have to find.

For conditions near the rules' family switch (:math:`\mu\Omega` = 0.06-0.25, the validation set's
:func:`.validation_set.validation_conditions` there), episodes of ``ChatteringMeasuredResidual-v0``
(40 decisions, drift as registered or ``--drift``) under fixed residual actions:

* ``zero``: the base, i.e. ``hb_identify`` bit for bit; its median :math:`\hat\mu/\mu` over the
  episode's steps (the disturbance biases the frequency-based estimate);
* ``sta``: STA forced (:math:`a_{select} = 1`) at the base's gains, and ``sta+c1``: the same with
  :math:`a_{c1}` = 0.5 (:math:`c_1 = 2^{1/3}` = 1.26 times the base's, 2.19).

Mean reward per step over ``--episodes`` seeds. These are fixed actions, not a design: they show
how much a residual policy that overrides the base's family there would gain.

::

    python -m studies.learned_schedules.identify_bias [--drift 0.05] [--episodes 4]
"""

from __future__ import annotations

import argparse

import numpy as np

__all__ = ["identify_bias", "main"]

_ACTIONS = {"zero": (0.0, 0.0), "sta": (1.0, 0.0), "sta+c1": (1.0, 0.5)}


def _episode(action, condition, drift, seeds, steps=40):
    from chatter_gym.envs import ChatteringVectorEnv, unsquash_log
    from chatter_gym.envs.registration import MEASURED_RESIDUAL_ENV_ID, env_kwargs_of

    env = ChatteringVectorEnv(len(seeds), max_episode_steps=steps,
                              **env_kwargs_of(MEASURED_RESIDUAL_ENV_ID, {"drift": drift}))
    obs, info = env.reset(seed=list(seeds), options={k: condition[k] for k in ("mu", "alpha", "Omega")})
    a = np.zeros((len(seeds), 4), np.float32)
    a[:, 0], a[:, 1] = action
    total, ratios = np.zeros(len(seeds)), []
    for _ in range(steps):
        obs, r, _, _, info = env.step(a)
        total += r
        ratios.append(unsquash_log(obs[:, 9], "mu") / info["mu"])
    env.close()
    return float(np.mean(total / steps)), float(np.median(ratios))


def identify_bias(drift: float = 0.05, episodes: int = 4, x_range=(0.06, 0.25)) -> list[dict]:
    """One row per validation condition with mu*Omega in ``x_range`` (module docstring)."""
    from .validation_set import validation_conditions

    seeds = list(range(int(episodes)))
    rows = []
    for c in validation_conditions():
        x = c["mu"] * c["Omega"]
        if not x_range[0] <= x <= x_range[1]:
            continue
        row = {"x": x, "mu": c["mu"], "Omega": c["Omega"]}
        for name, action in _ACTIONS.items():
            row[name], ratio = _episode(action, c, drift, seeds)
            if name == "zero":
                row["mu_hat_over_mu"] = ratio
        rows.append(row)
    return rows


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m studies.learned_schedules.identify_bias", description=__doc__.split("\n\n")[0])
    p.add_argument("--drift", type=float, default=0.05)
    p.add_argument("--episodes", type=int, default=4)
    args = p.parse_args(argv)
    print("| mu*Omega | median mu_hat/mu | hb_identify (zero) | STA forced | STA forced, c1 x 1.26 |")
    print("|---|---|---|---|---|")
    for r in identify_bias(args.drift, args.episodes):
        print(f"| {r['x']:.3g} | {r['mu_hat_over_mu']:.2f} | {r['zero']:.3f} | {r['sta']:.3f} | {r['sta+c1']:.3f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

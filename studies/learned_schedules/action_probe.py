r"""The deterministic residual action of trained setting-A models at the validation conditions.

For each run directory (``model.zip`` + ``config.yml`` of ``ChatteringResidual-v0``), the action
``model.predict(obs, deterministic=True)`` at the first decision of each condition of
:func:`.validation_set.validation_conditions` with :math:`\mu\Omega` in ``--x-range``, and the
policy's final exploration std per component. A component within the dead band
(:data:`~chatter_gym.envs.residual.RESIDUAL_DEADBAND`) applies the rule's coefficient exactly;
where the reward is flat in it, PPO has no gradient there and the mean may wander to the band's
edge. Marked ``*`` beyond the band.

::

    python -m studies.learned_schedules.action_probe RUN_DIR [RUN_DIR ...] [--component 3] [--x-range 0.3 100]
"""

from __future__ import annotations

import argparse

import numpy as np

__all__ = ["probe", "main"]

_NAMES = ("select", "c1", "c2", "m")


def probe(run, component: int = 3, x_range=(0.3, 100.0)) -> dict:
    """``{"x": [...], "action": [...], "std": [...]}`` for one run (module docstring)."""
    from chatter_gym.envs import ChatteringEnv
    from chatter_gym.envs.registration import env_kwargs_of

    from agents.training import load_model
    from .validation_set import validation_conditions

    model, cfg = load_model(run)
    conds = [c for c in validation_conditions() if x_range[0] <= c["mu"] * c["Omega"] <= x_range[1]]
    env = ChatteringEnv(**env_kwargs_of(cfg["env_id"], cfg.get("env_kwargs")))
    obs = np.stack([env.reset(seed=0, options={k: c[k] for k in ("mu", "alpha", "Omega")})[0] for c in conds])
    act, _ = model.predict(obs, deterministic=True)
    std = np.exp(model.policy.log_std.detach().numpy()) if hasattr(model.policy, "log_std") else np.full(act.shape[1], np.nan)
    return {"x": [c["mu"] * c["Omega"] for c in conds], "action": act[:, int(component)].tolist(),
            "std": std.tolist()}


def main(argv: list[str] | None = None) -> int:
    from chatter_gym.envs.residual import RESIDUAL_DEADBAND

    p = argparse.ArgumentParser(prog="python -m studies.learned_schedules.action_probe", description=__doc__.split("\n\n")[0])
    p.add_argument("runs", nargs="+")
    p.add_argument("--component", type=int, default=3, choices=range(4), help="0 select, 1 c1, 2 c2, 3 m (default)")
    p.add_argument("--x-range", type=float, nargs=2, default=(0.3, 100.0), metavar=("LO", "HI"))
    args = p.parse_args(argv)
    for run in args.runs:
        r = probe(run, args.component, tuple(args.x_range))
        cells = " ".join(f"{x:.2g}:{a:+.2f}{'*' if abs(a) > RESIDUAL_DEADBAND else ''}" for x, a in zip(r["x"], r["action"]))
        print(f"{run}: a_{_NAMES[args.component]} at mu*Omega = {cells} | std {np.round(r['std'], 3).tolist()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

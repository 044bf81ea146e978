r"""What a decision of ``Chattering-v0`` costs and how much its reward moves when the levers of issue
27, item 3 are turned: the steps per chattering period, the steps per disturbance period, the
decision window (``periods``) and its settling part (``settle_periods``).

Each setting runs the same episodes: the PPO recipe's env (``agents/hyperparams/ppo.yml``,
``Chattering-v0``: the hybrid family in the robust box, the training ranges), reset with seed k for
k < ``--conditions``, then ``--decisions`` fixed actions drawn from a generator seeded k (the same for
every setting). For every decision it records the reward, the divergence flag, the kernel steps
(T / dt) and the wall time of its simulation (``ChatteringCore.advance``: the kernel call and the
metrics; the env's Python around it does not depend on these levers), the better of two runs.

Two differences per decision, against two references at 400 steps per chattering period and per
disturbance period (fine enough that their own error is far below what is measured):

* **numerical**: the setting against the reference *of its own window* (the same ``periods``,
  ``settle_periods``): the error of the resolution alone;
* **definition**: the reference of the setting's window against that of the default window: how
  much a shorter window changes what the reward measures (zero for the resolution levers).

Run from the repository root: ``python -m studies.decision_cost.decision_cost [--conditions 48]
[--decisions 4] [--json out.json]`` (a couple of minutes).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

#: name -> (periods, settle_periods, steps_per_period, steps_per_disturbance_period); the first is the env's
SETTINGS = {
    "default (16, 6, 32, 16)": (16, 6, 32, 16),
    "24 steps per period": (16, 6, 24, 16),
    "12 steps per disturbance period": (16, 6, 32, 12),
    "8 steps per disturbance period": (16, 6, 32, 8),
    "24 and 12 steps": (16, 6, 24, 12),
    "window 12, settle 4": (12, 4, 32, 16),
    "window 10, settle 4": (10, 4, 32, 16),
    "window 8, settle 3": (8, 3, 32, 16),
}
FINE = (400, 400)


def recipe_kwargs() -> dict:
    """The env arguments of the PPO recipe of Chattering-v0 (as ``chatter-gym train`` resolves them)."""
    from agents.training import env_kwargs_of, resolve_config

    return env_kwargs_of(resolve_config("Chattering-v0"))


def run(setting: tuple[int, int, int, int], conditions: int, decisions: int, kwargs: dict) -> dict:
    """Reward, divergence, kernel steps and wall seconds of every decision (conditions x decisions)."""
    from chatter_gym.envs import ChatteringEnv

    periods, settle, spp, sppd = setting
    env = ChatteringEnv(**kwargs, periods=periods, settle_periods=settle, steps_per_period=spp,
                        steps_per_disturbance_period=sppd)
    out = {k: np.zeros((conditions, decisions)) for k in ("reward", "diverged", "steps", "seconds", "sta", "spp")}
    spent = [0.0]
    advance = env._core.advance

    def timed(active):  # the decision's simulation: LoopBatch.advance, the kernel call within it
        t0 = time.perf_counter()
        advance(active)
        spent[0] = time.perf_counter() - t0

    env._core.advance = timed
    for k in range(conditions):
        env.reset(seed=k)
        rng = np.random.default_rng(k)
        actions = rng.uniform(env.action_space.low, env.action_space.high, (decisions, *env.action_space.shape))
        core = env._core
        for j, a in enumerate(actions):
            _, r, term, _, info = env.step(a.astype(np.float32))
            out["seconds"][k, j] = spent[0]
            out["reward"][k, j] = r
            out["diverged"][k, j] = info["diverged"]
            out["steps"][k, j] = core.T[0] / core.batch.dt[0]
            out["sta"][k, j] = info["sta"]
            # the steps per *measured* chattering period (the step is set by the HB period at the
            # amplitude-optimal STA gains, which the applied gains need not chatter at)
            out["spp"][k, j] = (2 * np.pi / info["frequency"] / core.batch.dt[0]
                                if info["oscillating"] and info["frequency"] > 0 else np.nan)
            if term:  # a diverged loop ends the episode: the rest of its row is that decision's
                for key in out:
                    out[key][k, j:] = out[key][k, j]
                break
    return out


def _spread(d: np.ndarray) -> dict:
    d = np.abs(d).ravel()
    return {"median": float(np.median(d)), "p95": float(np.quantile(d, 0.95)), "max": float(d.max())}


def study(conditions: int = 48, decisions: int = 4) -> dict:
    kwargs = recipe_kwargs()
    default = next(iter(SETTINGS.values()))
    runs, refs = {}, {}
    for name, s in SETTINGS.items():
        runs[name] = run(s, conditions, decisions, kwargs)
        again = run(s, conditions, decisions, kwargs)  # the same numbers; the time: the better of two runs
        if not np.array_equal(again["reward"], runs[name]["reward"]):
            raise RuntimeError(f"{name}: a second run gave other rewards (the env is deterministic)")
        runs[name]["seconds"] = np.minimum(runs[name]["seconds"], again["seconds"])
        window = s[:2]
        if window not in refs:
            refs[window] = run(window + FINE, conditions, decisions, kwargs)
    base = runs[next(iter(SETTINGS))]
    rows = {}
    for name, s in SETTINGS.items():
        r, ref, ref0 = runs[name], refs[s[:2]], refs[default[:2]]
        both = (r["diverged"] == 0) & (ref["diverged"] == 0) & (ref0["diverged"] == 0)
        rows[name] = {
            "setting": list(s),
            "steps_per_decision": float(r["steps"].mean()),
            "us_per_decision": 1e6 * float(r["seconds"].mean()),
            "cost_vs_default": float(r["seconds"].sum() / base["seconds"].sum()),
            "numerical": _spread((r["reward"] - ref["reward"])[both]),
            "definition": _spread((ref["reward"] - ref0["reward"])[both]),
            "divergence_differs": int(np.sum(r["diverged"] != ref["diverged"])),
            "decisions": int(r["reward"].size),
        }
    return {"conditions": conditions, "decisions": decisions, "fine": list(FINE), "rows": rows,
            "resolution": resolution(base, refs[default[:2]])}


#: bins of the steps per measured chattering period in :func:`resolution`
SPP_BINS = ((0.0, 20.0), (20.0, 28.0), (28.0, 64.0), (64.0, np.inf))


def resolution(r: dict, ref: dict) -> dict:
    """The default setting's steps per measured chattering period, by family: (share, numerical
    |dr| median and largest) of the oscillating decisions in each of :data:`SPP_BINS`, and the
    quantiles 1, 5, 50, 95 %."""
    out = {}
    ok = (r["diverged"] == 0) & (ref["diverged"] == 0) & np.isfinite(r["spp"])
    for family, mask in (("STA", r["sta"] == 1), ("FOSMC", r["sta"] == 0)):
        m = ok & mask
        spp, dr = r["spp"][m], np.abs(r["reward"] - ref["reward"])[m]
        bins = []
        for lo, hi in SPP_BINS:
            b = (spp >= lo) & (spp < hi)
            bins.append({"range": [lo, hi], "share": float(b.mean()) if spp.size else 0.0,
                         "median": float(np.median(dr[b])) if b.any() else None,
                         "max": float(dr[b].max()) if b.any() else None})
        out[family] = {"decisions": int(m.sum()), "bins": bins,
                       "quantiles": dict(zip(("1", "5", "50", "95"),
                                             np.quantile(spp, [0.01, 0.05, 0.5, 0.95]).tolist() if spp.size
                                             else [None] * 4))}
    return out


def markdown(res: dict) -> str:
    lines = ["| setting (periods, settle, steps per period, per disturbance period) | kernel steps per decision | "
             "simulation, us per decision | time vs default | numerical \\|dr\\| median / p95 / max | "
             "definition \\|dr\\| median / p95 / max | divergence differs |",
             "|---|---|---|---|---|---|---|"]
    for name, r in res["rows"].items():
        n, d = r["numerical"], r["definition"]
        lines.append(f"| {name} | {r['steps_per_decision']:.0f} | {r['us_per_decision']:.0f} | "
                     f"{r['cost_vs_default']:.2f} | {n['median']:.1e} / {n['p95']:.1e} / {n['max']:.1e} | "
                     f"{d['median']:.1e} / {d['p95']:.1e} / {d['max']:.1e} | {r['divergence_differs']} of "
                     f"{r['decisions']} |")
    lines += ["", "| default setting, family | decisions | steps per measured period, 1 / 5 / 50 / 95 % | "
              + " | ".join(f"{lo:g}-{hi:g}: share, numerical \\|dr\\| median / max" for lo, hi in SPP_BINS) + " |",
              "|---|---|---|" + "---|" * len(SPP_BINS)]
    for family, f in res["resolution"].items():
        q = " / ".join("-" if v is None else f"{v:.1f}" for v in f["quantiles"].values())
        cells = ["-" if b["median"] is None else f"{b['share']:.0%}, {b['median']:.1e} / {b['max']:.1e}"
                 for b in f["bins"]]
        lines.append(f"| {family} | {f['decisions']} | {q} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--conditions", type=int, default=48)
    p.add_argument("--decisions", type=int, default=4)
    p.add_argument("--json", default=None, help="also write the figures here")
    a = p.parse_args(argv)
    res = study(a.conditions, a.decisions)
    print(markdown(res))
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(res, fh, indent=1)


if __name__ == "__main__":
    main()

"""Speed of two checkouts side by side (not a test): kernel ns/step (1 and 64 loops), env time
per step (single, vector of 16), a reset of the vector env's 16 loops (conditions, references,
loops: the core's ``begin_reset``), a step of the unknown-actuator setting's vector env of 16
(``ChatteringMeasuredResidual-v0``: drift and hb_identify's base every step), and on the paper
loop (mu = 0.01, F = sin(10 t)) at the env's 32 steps per chattering period: the kernel's time per
chattering period under STA (HB amplitude-optimal gains) and the ideal relay (M = 1.2), a switch's
cost in plain steps (ns per step at 32 steps per period less that at 8192, per switch, over the
latter) and the amplitude's relative error against 2048 steps per period (F = 0: the disturbed STA
is chaotic); a 4-state loop's STA period (the generic path); these paper runs once with
``LoopBatch.advance``'s defaults (the first harmonic on, events to 1e-13) and once in the env's
setting (the first harmonic off, events to ``chatter_gym.envs.core.EVENT_RTOL`` in a tree that has
it, else the tree's default), the error always against the default at 2048. Each tree runs in fresh
processes, repetitions interleaved (order alternating), best of each; the machine is shared, so the
best and the median of per-repetition ratios are both printed.

    python benchmarks/compare_trees.py OLD_TREE NEW_TREE [REPETITIONS]

e.g. ``git worktree add /tmp/base <commit>`` (or ``git archive <commit> | tar -x -C /tmp/base``),
then ``python benchmarks/compare_trees.py /tmp/base .``.
"""

import json
import os
import statistics
import subprocess
import sys
SNIP = r'''
import json, math, time, runpy
import numpy as np
import chatter_gym
from chatter_gym.envs import ChatteringVectorEnv, ChatteringEnv
k = runpy.run_path("benchmarks/bench_kernel.py")
def venv_time(n, steps=30):
    v = ChatteringVectorEnv(n); v.action_space.seed(0); v.reset(seed=0)
    acts = [v.action_space.sample() for _ in range(steps)]
    t = time.perf_counter()
    for a in acts: v.step(a)
    return (time.perf_counter() - t) / steps * 1e3
def single_time(steps=40):
    e = ChatteringEnv(); e.action_space.seed(0); e.reset(seed=0)
    acts = [e.action_space.sample() for _ in range(steps)]
    t = time.perf_counter()
    for a in acts: e.step(a)
    return (time.perf_counter() - t) / steps * 1e3
def reset_time(n=16, reps=30):
    """one reset of all n sub-envs' loops, conditions and references (the core's begin_reset), ms"""
    v = ChatteringVectorEnv(n); v.reset(seed=0)
    core, idx = v._core, np.arange(n)
    core.begin_reset(idx)
    t = time.perf_counter()
    for _ in range(reps): core.begin_reset(idx)
    return (time.perf_counter() - t) / reps * 1e3
def measured_time(n=16, steps=20):
    """a step of the vector env of the unknown-actuator setting (drift, hb_identify's base), ms"""
    from chatter_gym.envs.registration import MEASURED_RESIDUAL_ENV_ID, env_kwargs_of
    v = ChatteringVectorEnv(n, **env_kwargs_of(MEASURED_RESIDUAL_ENV_ID)); v.action_space.seed(0); v.reset(seed=0)
    acts = [v.action_space.sample() for _ in range(steps)]
    t = time.perf_counter()
    for a in acts: v.step(a)
    return (time.perf_counter() - t) / steps * 1e3
from chatter_gym import Disturbance, FirstOrderSMC, Loop, SuperTwisting
from chatter_gym.hb import design_sta
from chatter_gym.sim import LoopBatch
import importlib, inspect
try:
    env_core = importlib.import_module("chatter_gym.envs.core")
except ImportError:
    env_core = None
ENV_KW = {"first_harmonic": False}
if hasattr(env_core, "EVENT_RTOL") and "event_rtol" in inspect.signature(LoopBatch.advance).parameters:
    ENV_KW["event_rtol"] = env_core.EVENT_RTOL
def paper_run(ctrl, period, spp, alpha, periods, loop=None, **kw):
    """(best seconds of `periods` chattering periods after 20 of settling, the amplitude measured)"""
    best = 1e9
    for _ in range(3):
        b = LoopBatch(loop or Loop.second_order_actuator(0.01), ctrl, Disturbance(alpha, 10.0), dt=period / spp)
        b.advance(20 * period, **kw)
        t = time.perf_counter()
        m = b.advance(periods * period, measure_from=0.0, **kw)
        best = min(best, time.perf_counter() - t)
    return best, float(m["amplitude"][0])
def paper_loop(name, ctrl, period):
    t32, _ = paper_run(ctrl, period, 32, 1.0, 400)
    t_plain, _ = paper_run(ctrl, period, 8192, 1.0, 20)
    plain_ns = t_plain / (20 * 8192) * 1e9
    _, a32 = paper_run(ctrl, period, 32, 0.0, 60)
    _, ref = paper_run(ctrl, period, 2048, 0.0, 60)
    t_env, _ = paper_run(ctrl, period, 32, 1.0, 400, **ENV_KW)
    _, a_env = paper_run(ctrl, period, 32, 0.0, 60, **ENV_KW)
    return {f"{name} period (32 steps), us": t32 / 400 * 1e6,
            f"{name} switch, plain steps": (t32 / (400 * 32) * 1e9 - plain_ns) * 32 / 2 / plain_ns,
            f"{name} amplitude error (32 steps)": abs(a32 / ref - 1),
            f"{name} period, env's setting, us": t_env / 400 * 1e6,
            f"{name} amplitude error, env's setting": abs(a_env / ref - 1)}
venv_time(4, 3); k["kernel_ns_per_step"](1, 0.3)
out = {"kernel 1 loop, ns/step": min(k["kernel_ns_per_step"](1, 0.6) for _ in range(5)),
       "kernel 64 loops, ns/loop-step": min(k["kernel_ns_per_step"](64, 0.2) for _ in range(3)),
       "single env, ms/step": min(single_time() for _ in range(5)),
       "vector env 16, ms/step": min(venv_time(16) for _ in range(5)),
       "vector env 16, reset of all, ms": min(reset_time() for _ in range(5)),
       "measured residual env 16, ms/step": min(measured_time() for _ in range(3))}
d = design_sta(10.0, mu=0.01, objective="amplitude")
out.update(paper_loop("STA", SuperTwisting(d.k1, d.k2), 2 * math.pi / d.frequency))
out.update(paper_loop("relay", FirstOrderSMC(1.2), 2 * math.pi * 0.01))  # HB: w = 1/mu
# the generic path (state dimensions other than 3): STA on the paper's plant behind 1/(0.01 s + 1)^3
from chatter_gym.hb import harmonic_balance  # (not at the top level in every tree)
LOOP4 = Loop.from_coefficients([1.0], [1.0, 0.0], [1.0], [1e-6, 3e-4, 3e-2, 1.0])
T4 = 2 * math.pi / harmonic_balance(LOOP4, SuperTwisting(6.726, 11.0)).solutions[0].frequency
t4, _ = paper_run(SuperTwisting(6.726, 11.0), T4, 32, 1.0, 400, loop=LOOP4)
out["4-state STA period (32 steps), us"] = t4 / 400 * 1e6
print(json.dumps(out))
'''
if len(sys.argv) < 3:
    sys.exit(__doc__)
TREES = {"old": os.path.abspath(sys.argv[1]), "new": os.path.abspath(sys.argv[2])}
reps = int(sys.argv[3]) if len(sys.argv) > 3 else 6
res = {t: [] for t in TREES}
for r in range(reps):
    for t in (list(TREES) if r % 2 == 0 else list(TREES)[::-1]):
        env = dict(os.environ, PYTHONPATH=TREES[t], OMP_NUM_THREADS="1")
        p = subprocess.run([sys.executable, "-c", SNIP], cwd=TREES[t], env=env, capture_output=True, text=True)
        if p.returncode:
            sys.exit(p.stderr[-3000:])
        res[t].append(json.loads(p.stdout.strip().splitlines()[-1]))
        print(r, t, {k: round(v, 3) for k, v in res[t][-1].items()}, flush=True)
print(f"\n{'(lower is better)':38s} {'old best':>9s} {'new best':>9s} {'new/old':>8s} {'median ratio':>13s}")
for key in res["old"][0]:
    o = [x[key] for x in res["old"]]
    n = [x[key] for x in res["new"]]
    med = statistics.median([b / a for a, b in zip(o, n)])
    print(f"{key:38s} {min(o):9.3g} {min(n):9.3g} {min(n) / min(o):8.3f} {med:13.3f}")

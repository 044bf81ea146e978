"""Speed of two checkouts side by side (not a test): kernel ns/step (1 and 64 loops) and env time
per step (single, vector of 16), each tree in fresh processes, repetitions interleaved (order
alternating), best of each; the machine is shared, so the best and the median of per-repetition
ratios are both printed.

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
import json, time, runpy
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
venv_time(4, 3); k["kernel_ns_per_step"](1, 0.3)
out = {"kernel 1 loop, ns/step": min(k["kernel_ns_per_step"](1, 0.6) for _ in range(5)),
       "kernel 64 loops, ns/loop-step": min(k["kernel_ns_per_step"](64, 0.2) for _ in range(3)),
       "single env, ms/step": min(single_time() for _ in range(5)),
       "vector env 16, ms/step": min(venv_time(16) for _ in range(5))}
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
print(f"\n{'time (lower is better)':32s} {'old best':>9s} {'new best':>9s} {'new/old':>8s} {'median ratio':>13s}")
for key in res["old"][0]:
    o = [x[key] for x in res["old"]]
    n = [x[key] for x in res["new"]]
    med = statistics.median([b / a for a, b in zip(o, n)])
    print(f"{key:32s} {min(o):9.3f} {min(n):9.3f} {min(n) / min(o):8.3f} {med:13.3f}")

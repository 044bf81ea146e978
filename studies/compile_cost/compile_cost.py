"""Where a cold start's compile goes: numba's compile events of one call, function by function.

A call of ``benchmarks/bench_cold_start.py`` (the env's first step by default) runs in a
new process on the tree ``--tree`` (default the repository root) with ``NUMBA_CACHE_DIR`` an empty
directory, so every function it needs compiles; numba's ``"numba:compile"`` events
(``numba.core.event``) give each compile's wall time, nested as the compiles are (a caller's
compile types its callees). Printed: the process's CPU seconds, the events' total, and the
functions by *exclusive* time (a compile less the compiles nested in it), each with its count::

    python -m studies.compile_cost.compile_cost [--tree PATH] [--call "env step"|simulate|...] [--top 15] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import runpy
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
#: The calls of benchmarks/bench_cold_start.py (one definition: its ``CALLS``), by name.
CALLS = runpy.run_path(str(ROOT / "benchmarks" / "bench_cold_start.py"))["CALLS"]
#: Run in the child: the call inside a recorder of numba's compile events, then the events as JSON
#: lines ``[start, time, function name]`` on the last line of stdout.
_CHILD = r'''
import json, time, io, contextlib
from numba.core import event
with event.install_recorder("numba:compile") as rec:
    c0 = time.process_time()
    with contextlib.redirect_stdout(io.StringIO()):
        exec(compile(CALL, "<call>", "exec"))
    cpu = time.process_time() - c0
out = []
for ts, e in rec.buffer:
    d = e.data.get("dispatcher")
    name = getattr(getattr(d, "py_func", None), "__qualname__", str(d))
    mod = getattr(getattr(d, "py_func", None), "__module__", "")
    out.append([bool(e.is_start), ts, f"{mod}.{name}"])
print(json.dumps({"cpu": cpu, "events": out}))
'''


def exclusive_times(events) -> dict[str, list]:
    """``name -> [exclusive seconds, inclusive seconds, compiles]`` from nested start/end events
    (``[is_start, time, name]`` in time order; an end closes the latest open start)."""
    out: dict[str, list] = {}
    stack: list[list] = []  # [name, start, seconds of the compiles nested in it]
    for is_start, t, name in events:
        if is_start:
            stack.append([name, t, 0.0])
            continue
        if not stack:
            raise ValueError(f"an end event of {name!r} without its start")
        n, t0, nested = stack.pop()
        dur = t - t0
        row = out.setdefault(n, [0.0, 0.0, 0])
        row[0] += dur - nested
        row[1] += dur
        row[2] += 1
        if stack:
            stack[-1][2] += dur
    if stack:
        raise ValueError(f"{len(stack)} compile(s) never ended: {[s[0] for s in stack]}")
    return out


def measure(call: str = "env step", tree: Path = ROOT) -> dict:
    """The call's CPU seconds and its compile events, in a new process on ``tree`` from an empty
    numba cache: ``{"cpu", "events", "functions"}`` (``functions``: :func:`exclusive_times`)."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, PYTHONPATH=str(tree), NUMBA_CACHE_DIR=cache, OMP_NUM_THREADS="1",
                   CHATTER_GYM_NUMBA_CHECK="0")
        env.pop("NUMBA_DISABLE_JIT", None)
        p = subprocess.run([sys.executable, "-c", f"CALL = {CALLS[call]!r}\n" + _CHILD], cwd=tree, env=env,
                           capture_output=True, text=True)
    if p.returncode:
        raise RuntimeError(f"the call failed on {tree}:\n{p.stderr[-3000:]}")
    data = json.loads(p.stdout.strip().splitlines()[-1])
    data["functions"] = exclusive_times(data["events"])
    return data


def table(data: dict, top: int = 15) -> str:
    """The call's CPU, the events' total and the ``top`` functions by exclusive seconds (markdown)."""
    rows = sorted(data["functions"].items(), key=lambda kv: -kv[1][0])
    total = sum(r[0] for _, r in rows)
    lines = [f"CPU {data['cpu']:.1f} s; compile events {total:.1f} s over {sum(r[2] for _, r in rows)} compiles "
             f"of {len(rows)} functions", "", "| function | exclusive s | inclusive s | compiles |", "|---|---|---|---|"]
    lines += [f"| `{name}` | {ex:.2f} | {inc:.2f} | {n} |" for name, (ex, inc, n) in rows[:top]]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m studies.compile_cost.compile_cost", description=__doc__.split("\n\n")[0])
    ap.add_argument("--tree", type=Path, default=ROOT, help="the checkout to measure (default this one)")
    ap.add_argument("--call", default="env step", choices=sorted(CALLS))
    ap.add_argument("--top", type=int, default=15)
    ap.add_argument("--json", type=Path, default=None, help="also write the measurement here")
    a = ap.parse_args(argv)
    data = measure(a.call, a.tree.resolve())
    if a.json:
        a.json.write_text(json.dumps(data))
    print(table(data, a.top))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

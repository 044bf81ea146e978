"""``chatter-gym simulate``: steady-state chattering of one loop by simulation."""

from __future__ import annotations

import argparse
import signal
import sys
import threading
import time
import warnings

from .catalog import DEFAULT_X0
from .options import (add_controller_args, add_loop_args, controller_from_args, disturbance_from_args,
                      loop_from_args, print_json)

__all__ = ["add_simulate_parser", "run_simulate", "UNSTEADY_EXIT"]

#: Exit status of ``--require-steady`` for a result that is not steady (2 is a user error).
UNSTEADY_EXIT = 3


def add_simulate_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser("simulate", help="measure chattering in simulation",
                              description="Simulate the closed loop until the chattering is steady "
                                          "(or to --t-final) and report its amplitude, frequency and power.")
    add_loop_args(p)
    add_controller_args(p)
    g = p.add_argument_group("simulation")
    g.add_argument("--x0", type=float, default=DEFAULT_X0,
                   help=f"initial sigma, actuator at rest (default {DEFAULT_X0}: any non-zero value starts "
                        "the oscillation)")
    g.add_argument("--t-final", type=float, default=None,
                   help="simulate exactly [0, t_final] (default: until two windows agree)")
    g.add_argument("--dt", type=float, default=None, help="step (default: automatic, see docs/simulation.md)")
    g.add_argument("--force", action="store_true",
                   help="run beyond the step budget (chatter_gym.sim.budget; Ctrl-C still stops it)")
    g.add_argument("--require-steady", action="store_true",
                   help=f"exit with status {UNSTEADY_EXIT} (after the output) when the result is not steady; without "
                        "it such a result exits 0, flagged steady=false with a warning on stderr")
    g.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run_simulate)
    return p


def run_simulate(args: argparse.Namespace) -> int:
    from ..sim.steady import UnresolvedStepWarning, UnsteadyWarning, simulate  # numba: not for --help

    loop = loop_from_args(args)
    with _ProgressBar() as bar, _CtrlC() as ctrl_c, warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", UnresolvedStepWarning)
        warnings.simplefilter("always", UnsteadyWarning)  # a result that is not steady always says so

        def progress(done: float, total: float) -> None:  # between kernel calls
            ctrl_c.check()
            bar.update(done, total)

        r = simulate(loop, controller_from_args(args), disturbance_from_args(args), x0=args.x0,
                     dt=args.dt, t_final=args.t_final, force=args.force, progress=progress)
    for w in caught:
        print(f"chatter-gym simulate: warning: {w.message}", file=sys.stderr)
    d = r.to_dict()
    d["warnings"] = [str(w.message) for w in caught]
    status = UNSTEADY_EXIT if args.require_steady and not r.steady else 0
    if args.json:
        print_json(d)
        return status
    print(f"controller {args.controller}, W(s) = ({_poly(loop.W.num)}) / ({_poly(loop.W.den)})")
    print(f"  amplitude (sup|sigma|)   {r.amplitude:.6e}")
    print(f"  half peak-to-peak        {r.half_peak_to_peak:.6e}")
    print(f"  first harmonic           {r.first_harmonic:.6e}")
    print(f"  frequency                {r.frequency:.6f} rad/s")
    print(f"  power  <dsigma/dt ^2>    {r.power:.6e}")
    print(f"  power  A1^2 w^2 / 2      {r.power_first_harmonic:.6e}")
    print(f"  window {r.window:.4g} s ({r.n_periods} periods) ending at t = {r.t_final:.6g} s, dt = {r.dt:.3e}")
    flags = [k for k in ("steady", "diverged", "growing", "oscillating", "resolved") if d[k]]
    print(f"  flags: {', '.join(flags) or 'none'}; zeno steps {r.zeno_steps}")
    if not r.steady:
        print("  NOT STEADY: these numbers are the last window's, not a steady chattering (see the warning)")
    return status


class _CtrlC:
    """Ctrl-C during a run: Python's KeyboardInterrupt, raised again between kernel calls
    (:meth:`check`) if it was lost. CPython prints and drops an exception raised in a finalizer
    (``__del__``, a weakref callback) or a ctypes callback, and a pending signal's handler can run in
    any of them (a cold process has many, numba's); the forced run (``--force --t-final 1e8``) would
    then go on for hours. The handler is installed in the main thread only (where signals are
    handled) and restored on exit."""

    def __init__(self):
        self.hit, self._old = False, None

    def _handler(self, signum, frame):
        self.hit = True
        raise KeyboardInterrupt

    def check(self) -> None:
        if self.hit:
            raise KeyboardInterrupt

    def __enter__(self):
        if threading.current_thread() is threading.main_thread() and signal.getsignal(signal.SIGINT) is \
                signal.default_int_handler:
            self._old = signal.signal(signal.SIGINT, self._handler)
        return self

    def __exit__(self, *exc):
        if self._old is not None:
            signal.signal(signal.SIGINT, self._old)
        return False


class _ProgressBar:
    """A tqdm bar over simulated time for runs that take more than a few seconds (if tqdm is there)."""

    def __init__(self, min_seconds: float = 3.0):
        self.min_seconds, self.bar, self.t0 = min_seconds, None, time.monotonic()

    def update(self, done: float, total: float) -> None:
        if self.bar is None:
            if time.monotonic() - self.t0 < self.min_seconds or not sys.stderr.isatty():
                return
            try:
                from tqdm import tqdm
            except ImportError:
                return
            self.bar = tqdm(total=total, unit="s", desc="simulated time", file=sys.stderr)
        self.bar.total = total
        self.bar.n = done
        self.bar.refresh()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self.bar is not None:
            self.bar.close()
        return False


def _poly(c) -> str:
    deg = len(c) - 1
    terms = [f"{v:g}" + (f" s^{deg - i}" if deg - i > 1 else (" s" if deg - i == 1 else ""))
             for i, v in enumerate(c) if v != 0]
    return " + ".join(terms)

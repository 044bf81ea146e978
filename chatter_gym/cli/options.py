"""Command-line options shared by ``simulate``, ``hb`` and the other subcommands.

One definition of the loop and controller options, so that ``chatter-gym hb`` takes exactly
the options of ``chatter-gym simulate``, and one of the execution options (``--backend``,
``--address``, ``--n-jobs``) for every command that hands work to
:func:`chatter_gym.execution.make_executor`.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from ..designs import K2_FACTOR, LEVANT_C1
from ..execution import BACKENDS, Executor, make_executor
from ..params import Disturbance, FirstOrderSMC, Loop, PowerFractional, SuperTwisting
from ..validation import jsonable, non_finite_paths

__all__ = ["add_loop_args", "add_controller_args", "loop_from_args", "controller_from_args",
           "disturbance_from_args", "print_json", "add_execution_args", "check_execution_args",
           "executor_from_args", "check_writable_dir"]


def _floats(text: str) -> list[float]:
    """Parse ``"1,0.5,1"`` or ``"1 0.5 1"`` into floats (coefficients, highest power first).

    An empty item (``"1,,1"``) is an error, not a dropped coefficient: it would change the degree."""
    items = [p.strip() for p in text.split(",")] if "," in text else text.split()
    if not items or any(p == "" for p in items):
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers with no empty item, got {text!r}")
    try:
        return [float(p) for p in items]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None


def add_loop_args(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("loop (paper 000 by --mu, or a general loop by coefficients)")
    g.add_argument("--mu", type=float, default=None,
                   help="actuator time constant of the loop 1/(s (mu s + 1)^2) (default 0.01 "
                        "unless a general loop is given)")
    g.add_argument("--plant-num", type=_floats, default=None, help="plant numerator, highest power first")
    g.add_argument("--plant-den", type=_floats, default=None, help="plant denominator")
    g.add_argument("--actuator-num", type=_floats, default=None, help="actuator numerator (default 1)")
    g.add_argument("--actuator-den", type=_floats, default=None, help="actuator denominator (default 1)")
    d = p.add_argument_group("disturbance F = alpha sin(Omega t)")
    d.add_argument("--alpha", type=float, default=0.0, help="disturbance amplitude (default 0)")
    d.add_argument("--Omega", type=float, default=1.0, help="disturbance frequency, rad/s (default 1)")


def add_controller_args(p: argparse.ArgumentParser, default: str = "sta") -> None:
    g = p.add_argument_group("controller")
    g.add_argument("--controller", choices=("fosmc", "sta", "pfsm"), default=default,
                   help=f"controller family (default {default})")
    g.add_argument("--M", type=float, default=1.0, help="FOSMC relay gain (default 1)")
    g.add_argument("--hysteresis", type=float, default=0.0, help="FOSMC hysteresis half-width b (default 0)")
    g.add_argument("--boundary-layer", type=float, default=0.0,
                   help="FOSMC boundary-layer width eps, u = -M sat(sigma/eps) (default 0: ideal relay)")
    g.add_argument("--k1", type=float, default=None,
                   help="STA proportional gain (default 1.5 sqrt(Delta) with Delta = 1 if no disturbance)")
    g.add_argument("--k2", type=float, default=None, help="STA integral gain (default 1.1 Delta)")
    g.add_argument("--beta", type=float, default=1.0, help="PFSM gain (default 1)")
    g.add_argument("--rho", type=float, default=None,
                   help="exponent: STA default 0.5, PFSM default 1/3")


def loop_from_args(args: argparse.Namespace) -> Loop:
    general = any(getattr(args, k) is not None for k in ("plant_num", "plant_den", "actuator_num", "actuator_den"))
    if general:
        if args.mu is not None:
            raise ValueError("--mu selects the paper-000 loop; do not combine it with --plant-*/--actuator-*")
        if args.plant_num is None or args.plant_den is None:
            raise ValueError("a general loop needs both --plant-num and --plant-den")
        return Loop.from_coefficients(args.plant_num, args.plant_den,
                                      args.actuator_num or [1.0], args.actuator_den or [1.0])
    return Loop.second_order_actuator(0.01 if args.mu is None else args.mu)


def disturbance_from_args(args: argparse.Namespace) -> Disturbance:
    return Disturbance(alpha=args.alpha, Omega=args.Omega)


def controller_from_args(args: argparse.Namespace):
    dist = disturbance_from_args(args)
    if args.controller == "fosmc":
        return FirstOrderSMC(args.M, hysteresis=args.hysteresis, boundary_layer=args.boundary_layer)
    if args.controller == "pfsm":
        return PowerFractional(args.beta, 1.0 / 3.0 if args.rho is None else args.rho)
    # STA defaults: Levant's classical gains for the given disturbance (Delta = 1 if none)
    Delta = dist.Delta if dist.Delta > 0 else 1.0
    k1 = LEVANT_C1 * math.sqrt(Delta) if args.k1 is None else args.k1
    k2 = K2_FACTOR * Delta if args.k2 is None else args.k2
    return SuperTwisting(k1, k2, 0.5 if args.rho is None else args.rho)


def print_json(obj: Any) -> None:
    """One complete, valid JSON document on stdout, or nothing (a ``ValueError`` for the caller).

    Non-finite numbers become ``null`` and are listed under ``"non_finite"`` (a dict only), so a
    reader never meets ``Infinity`` or half an object: the text is built first, then written."""
    clean = jsonable(obj)
    if isinstance(clean, dict):
        clean["non_finite"] = non_finite_paths(obj)
    text = json.dumps(clean, indent=2, allow_nan=False)
    sys.stdout.write(text + "\n")


def add_execution_args(p: argparse.ArgumentParser, n_jobs_default: int = 2) -> None:
    """``--backend``, ``--address`` and ``--n-jobs`` (one definition for every subcommand)."""
    g = p.add_argument_group("execution (docs/scale-out.md)")
    g.add_argument("--backend", choices=BACKENDS, default="local",
                   help="local: this machine's processes; ray: Ray tasks (default local)")
    g.add_argument("--address", default=None, metavar="ADDR",
                   help="Ray cluster to join: 'auto' (a running cluster) or ray://host:port; default: a private "
                        "local Ray with --n-jobs CPUs")
    g.add_argument("--n-jobs", type=int, default=n_jobs_default,
                   help=f"parallel tasks on this machine (default {n_jobs_default}; a joined cluster uses its size)")


def check_execution_args(args: argparse.Namespace) -> None:
    """``ValueError`` for inconsistent ``--backend/--address/--n-jobs``."""
    if args.n_jobs < 1:
        raise ValueError(f"--n-jobs must be >= 1, got {args.n_jobs}")
    if args.address is not None and args.backend != "ray":
        raise ValueError("--address needs --backend ray")


def executor_from_args(args: argparse.Namespace) -> Executor:
    """The executor of ``--backend/--address/--n-jobs`` (close it, or use it as a context manager)."""
    check_execution_args(args)
    return make_executor(args.backend, n_jobs=args.n_jobs, address=args.address)


def check_writable_dir(flag: str, value) -> None:
    """Refuse, before any work, a directory argument that is (or is under) an existing file."""
    if value is None:
        return
    for p in (Path(value), *Path(value).parents):
        if p.exists() and not p.is_dir():
            raise ValueError(f"{flag}: {p} is a file, not a directory")

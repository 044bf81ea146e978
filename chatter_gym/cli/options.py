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
import os
import sys
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from ..designs import K2_FACTOR, LEVANT_C1
from ..execution import BACKENDS, Executor, make_executor
from ..params import Disturbance, FirstOrderSMC, Loop, PowerFractional, SuperTwisting
from ..validation import jsonable, non_finite_paths
from .errors import InputError, describe_error, expected_errors

__all__ = ["add_loop_args", "add_controller_args", "loop_from_args", "controller_from_args",
           "disturbance_from_args", "print_json", "add_execution_args", "check_execution_args",
           "executor_from_args", "check_writable_dir", "check_writable_file", "check_plot_file", "check_seed",
           "check_matplotlib",
           "read_text", "parse_yaml", "load_yaml_file", "naming", "InputError"]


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
    """Before any work: ``ValueError`` for inconsistent ``--backend/--address/--n-jobs``, and a
    :class:`~chatter_gym.execution.BackendUnavailable` if nothing answers at ``--address`` (a TCP
    check bounded by ``chatter_gym.execution.CONNECT_TIMEOUT``; the command would otherwise find out
    only when its first task is sent)."""
    if args.n_jobs < 1:
        raise ValueError(f"--n-jobs must be >= 1, got {args.n_jobs}")
    if args.address is not None and args.backend != "ray":
        raise ValueError("--address needs --backend ray")
    if args.address is not None:
        from .. import execution

        with naming("--address"):  # a malformed address: a ValueError named for the flag
            execution.check_ray_address(args.address, reachable=False)
        execution.check_ray_address(args.address)  # nothing listens: BackendUnavailable, within seconds


def executor_from_args(args: argparse.Namespace) -> Executor:
    """The executor of ``--backend/--address/--n-jobs`` (close it, or use it as a context manager)."""
    check_execution_args(args)
    return make_executor(args.backend, n_jobs=args.n_jobs, address=args.address)


def read_text(path, name: str | None = None) -> str:
    """The UTF-8 text of the user's file ``path``; an :class:`InputError` naming ``name`` (default:
    the path) if it is missing, a directory or not UTF-8."""
    name = name or str(path)
    p = Path(path)
    if not p.exists():
        raise InputError(f"{name}: no such file")
    if p.is_dir():
        raise InputError(f"{name}: is a directory, not a file")
    with naming(name):
        return p.read_text(encoding="utf-8")


def parse_yaml(text: str, name: str) -> Any:
    """``yaml.safe_load(text)`` (data, never code); a syntax error becomes an :class:`InputError`
    that starts with ``name`` and gives the line and column (counted from 1).

    >>> parse_yaml("[1, 2]", "--hyperparams")
    [1, 2]
    >>> try:
    ...     parse_yaml("name: [1, 2", "s.yml")
    ... except ValueError as e:
    ...     print(e)
    s.yml: line 1, column 12: expected ',' or ']', but got '<stream end>' (while parsing a flow sequence)
    """
    import yaml

    with naming(name):
        return yaml.safe_load(text)


def load_yaml_file(path, name: str | None = None) -> Any:
    """The YAML (or JSON) data of the user's file ``path`` (:func:`read_text`, :func:`parse_yaml`)."""
    return parse_yaml(read_text(path, name), name or str(path))


@contextmanager
def naming(name: str):
    """Re-raise an expected error (:func:`~chatter_gym.cli.errors.expected_errors`) raised inside as an
    :class:`InputError` whose message starts with ``name`` (a file, or a flag and its value)."""
    try:
        yield
    except InputError:
        raise
    except Exception as e:
        if not isinstance(e, expected_errors()):
            raise
        text = describe_error(e)
        raise InputError(text if text.startswith(name) else f"{name}: {text}") from e


def check_writable_dir(flag: str, value) -> None:
    """Prove, before any work, that the directory ``value`` can be created and written.

    A path that is (or is under) an existing file is refused by name. Otherwise the directory is
    created, a probe file is created and removed in it, and the directories this created are removed
    again (the work creates them when it writes), so the check leaves the tree as it was.

    Raises
    ------
    InputError
        Naming ``flag``, the path and the reason (a file on the way, read-only, no permission).
    """
    if value is None:
        return
    path = Path(value)
    for p in (path, *path.parents):
        if p.exists() and not p.is_dir():
            raise InputError(f"{flag}: {p} is a file, not a directory" + ("" if p == path else f" (in {path})"))
    created = [p for p in (path, *path.parents) if not p.exists()]  # deepest first
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".write-probe-", dir=path)
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        raise InputError(f"{flag}: {path} is not writable ({e.strerror or e})") from None
    finally:
        for p in created:
            try:
                p.rmdir()
            except OSError:
                break


def check_writable_file(flag: str, value) -> None:
    """Prove, before any work, that the file ``value`` can be written: not a directory, its
    directory writable (:func:`check_writable_dir`), the file itself writable if it exists."""
    if value is None:
        return
    p = Path(value)
    if p.is_dir():
        raise InputError(f"{flag}: {p} is a directory; give a file name, e.g. {p / 'figure.png'}")
    check_writable_dir(f"{flag} {p}", p.parent)
    if p.exists() and not os.access(p, os.W_OK):
        raise InputError(f"{flag}: {p} is not writable")


def check_plot_file(flag: str, value) -> None:
    """:func:`check_writable_file`, and a file type matplotlib can write (by the suffix)."""
    if value is None:
        return
    check_writable_file(flag, value)
    check_matplotlib(flag)
    from matplotlib.figure import Figure

    kinds = Figure().canvas.get_supported_filetypes()
    suffix = Path(value).suffix.lower().lstrip(".")
    if suffix and suffix not in kinds:
        raise InputError(f"{flag}: {value}: matplotlib cannot write .{suffix} files; use one of "
                         f"{', '.join('.' + k for k in sorted(kinds))}")


def check_matplotlib(what: str) -> None:
    """An :class:`InputError` before any work if the figure ``what`` asks for cannot be drawn."""
    import importlib.util

    if importlib.util.find_spec("matplotlib") is None:
        raise InputError(f"{what} needs matplotlib: pip install 'chatter-gym[plot]' (or leave the figure out)")


def check_seed(flag: str, value) -> None:
    """A seed must be an integer >= 0 (numpy's and Gymnasium's seeding refuse a negative one)."""
    if value is not None and value < 0:
        raise InputError(f"{flag} must be an integer >= 0, got {value}")

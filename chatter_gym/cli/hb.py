"""``chatter-gym hb`` (the harmonic-balance prediction) and ``chatter-gym design`` (HB-optimal STA gains)."""

from __future__ import annotations

import argparse
import sys
import warnings

from ..designs import M_FACTOR
from ..params import FirstOrderSMC
from .catalog import DESIGN_OBJECTIVES as OBJECTIVES
from .catalog import HB_CONSTANTS as CONSTANTS
from .options import (add_controller_args, add_loop_args, controller_from_args, disturbance_from_args,
                      loop_from_args, print_json)

__all__ = ["add_hb_parser", "add_design_parser", "run_hb", "run_design"]


def add_hb_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser("hb", help="harmonic-balance prediction of chattering (A, w, P, stability)",
                              description="All periodic solutions of N(A, w) W(jw) = -1 for the given loop and "
                                          "controller (the disturbance options only set STA default gains).")
    add_loop_args(p)
    add_controller_args(p)
    p.add_argument("--method", choices=("df", "exact"), default="df",
                   help="df: describing function; exact: exact relay orbit (fosmc only) (default df)")
    p.add_argument("--constant", choices=CONSTANTS, default="exact",
                   help="Gamma-function constant: exact, or the papers' rounded 1.1128 (default exact)")
    p.add_argument("--floquet", action="store_true",
                   help="decide 'stable' by the Floquet multipliers of the exact orbit found from each solution "
                        "(chatter_gym.orbits.floquet_check; about a second, after the simulation kernel's one-time "
                        "compile) instead of Loeb's criterion, which can call an unstable cycle stable; Loeb's "
                        "verdict stays as loeb_stable, and decides where no orbit is found or its multipliers are "
                        "within 1e-9 of the unit circle (--method exact: the relay orbits' stability is Floquet's "
                        "already)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run_hb)
    return p


def run_hb(args: argparse.Namespace) -> int:
    from ..hb.solver import harmonic_balance  # scipy and numba: not for --help

    try:
        loop, ctrl = loop_from_args(args), controller_from_args(args)
        if args.method == "exact" and not (isinstance(ctrl, FirstOrderSMC) and ctrl.boundary_layer == 0):
            raise ValueError("--method exact needs --controller fosmc without --boundary-layer")
        res = harmonic_balance(loop, ctrl, method=args.method, constant=args.constant)
    except ValueError as e:
        print(f"chatter-gym hb: error: {e}", file=sys.stderr)
        return 2
    if args.floquet and args.method == "df":
        from ..orbits import floquet_check  # the CLI may import orbits; the library hb/ may not

        res = floquet_check(res, loop)
    if args.json:
        print_json(res.to_dict())
        return 0
    print(f"W(s) = {list(res.W.num)} / {list(res.W.den)};  {res.nonlinearity!r};  method {res.method}")
    if not res.exists:
        print(f"no periodic solution: {res.reason}")
    for s in res.solutions:
        print(f"A = {s.amplitude:.6g}  w = {s.frequency:.6g} rad/s  P = {s.power:.6g}  {_verdict(s)}, "
              f"residual {s.residual:.1e}")
    return 0


def _verdict(s) -> str:
    """The solution's stability and the test that decided it, with the other test's verdict beside it."""
    word = "stable" if s.stable else "unstable"
    if s.stability_test == "loeb":
        f = s.extra.get("floquet")
        if not f:
            why = " (the exact orbit's Floquet multipliers: --floquet)"
        else:
            why = f" (Floquet undecided: {f['reason']})" if f.get("found") else f" (no orbit matched: {f['reason']})"
        return f"{word} by Loeb (index {s.stability_index:.4g}){why}"
    f = s.extra.get("floquet", {})
    radius = f.get("spectral_radius", s.stability_index if s.method == "exact" else None)
    text = f"{word} by Floquet" + ("" if radius is None else f" (spectral radius {_radius(radius)})")
    if s.loeb_stable is not None:
        text += f", {'stable' if s.loeb_stable else 'unstable'} by Loeb (index {s.stability_index:.4g})"
    return text


def _radius(r: float) -> str:
    """A spectral radius to 4 digits, or as 1 +- its distance where 4 digits would show 1."""
    return f"1 {'+' if r > 1 else '-'} {abs(r - 1):.2g}" if f"{r:.4g}" == "1" and r != 1 else f"{r:.4g}"


def add_design_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser("design", help="STA gains minimising the HB amplitude or power (paper 000 III.E-F)",
                              description="k2 = k2-factor * Delta and k1 minimising the predicted amplitude or "
                                          "power; closed form for --mu, numerical for a general loop.")
    add_loop_args(p)
    b = p.add_argument_group("disturbance bounds (lower-case delta bounds F, upper-case Delta bounds dF/dt)")
    b.add_argument("--delta", type=float, default=None, metavar="BOUND_F",
                   help=f"bound on |F|: |F(t)| <= delta; sets the compared FOSMC's gain M = {M_FACTOR:g} delta "
                        "and the critical mu* (default alpha, or 1)")
    b.add_argument("--Delta", type=float, default=None, metavar="BOUND_DF",
                   help="bound on |dF/dt|: |dF/dt| <= Delta; sets the STA gains, k2 = k2-factor Delta and "
                        "k1 = c1 sqrt(Delta) (default alpha*Omega, or 1)")
    p.add_argument("--objective", choices=OBJECTIVES, default="amplitude", help="default amplitude")
    p.add_argument("--k2-factor", type=float, default=1.1, help="k2 = factor * Delta (default 1.1)")
    p.add_argument("--constant", choices=CONSTANTS, default="exact", help="Gamma-function constant (default exact)")
    p.add_argument("--round", type=int, default=None, dest="round_coefficient",
                   help="round k1/sqrt(Delta) to this many decimals, as the paper does (3)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run_design)
    return p


def run_design(args: argparse.Namespace) -> int:
    from ..hb.design import design_sta  # scipy and numba: not for --help
    from ..hb.solver import harmonic_balance

    try:
        loop = loop_from_args(args)
        disturbance_from_args(args)  # --alpha/--Omega are checked as simulate and hb check them
        alpha = args.alpha if args.alpha > 0 else None
        delta = args.delta if args.delta is not None else (alpha or 1.0)
        Delta = args.Delta if args.Delta is not None else (alpha * args.Omega if alpha else 1.0)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            if loop.mu is not None:
                d = design_sta(Delta, loop.mu, args.objective, delta=delta, k2_factor=args.k2_factor,
                               constant=args.constant, round_coefficient=args.round_coefficient)
                fosmc = harmonic_balance(loop, FirstOrderSMC(M_FACTOR * delta)).predicted()
            else:
                d = design_sta(Delta, None, args.objective, delta=delta, k2_factor=args.k2_factor,
                               constant=args.constant, loop=loop)
                fosmc = harmonic_balance(loop, FirstOrderSMC(M_FACTOR * delta)).predicted()
    except ValueError as e:
        print(f"chatter-gym design: error: {e}", file=sys.stderr)
        return 2
    out = d.to_dict()
    out["fosmc"] = None if fosmc is None else {"M": M_FACTOR * delta, "amplitude": fosmc.amplitude,
                                               "frequency": fosmc.frequency, "power": fosmc.power}
    out["warnings"] = [str(w.message) for w in caught]
    if args.json:
        print_json(out)
        return 0
    print(f"STA design ({d.objective}): k1 = {d.k1:.6g} = {d.k1_coefficient:.4f} sqrt(Delta), k2 = {d.k2:.6g}")
    if d.amplitude is not None:
        print(f"  predicted A = {d.amplitude:.6g}, w = {d.frequency:.6g} rad/s, P = {d.power:.6g}")
    print(f"  Remark 4 finite-time conditions: {d.finite_time}")
    if fosmc is not None:
        print(f"FOSMC M = 1.1 delta = {M_FACTOR * delta:.6g}: A = {fosmc.amplitude:.6g}, w = {fosmc.frequency:.6g}, "
              f"P = {fosmc.power:.6g}")
    if d.mu_star_amplitude is not None and loop.mu is not None:
        print(f"critical mu*: equal amplitude {d.mu_star_amplitude:.6g}, equal power {d.mu_star_power:.6g}")
    for w in out["warnings"]:
        print(f"warning: {w}")
    return 0

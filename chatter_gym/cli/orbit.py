"""``chatter-gym orbit``: the exact chattering orbit, its continuation, or the forced loop's dynamics."""

from __future__ import annotations

import argparse

from .catalog import CONTINUATION_PARAMETERS
from .options import (add_controller_args, add_loop_args, check_plot_file, controller_from_args,
                      disturbance_from_args, loop_from_args, print_json)

__all__ = ["add_orbit_parser", "run_orbit"]


def add_orbit_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser("orbit", help="exact periodic orbit, Floquet multipliers, continuation",
                              description="Periodic chattering orbit of the nominal loop by shooting on the "
                                          "simulator (period, amplitude, power, Floquet multipliers), its "
                                          "continuation in one parameter (--continue PARAM --to VALUE), or, "
                                          "with --alpha > 0 and --lyapunov, the forced loop's largest "
                                          "Lyapunov exponent and verdict.")
    add_loop_args(p)
    add_controller_args(p)
    g = p.add_argument_group("orbit")
    g.add_argument("--guess", choices=("simulation", "hb"), default="simulation",
                   help="start Newton from a simulation (the stable orbit) or from HB's predicted solution "
                        "(default simulation)")
    g.add_argument("--x0", type=float, default=None,
                   help="initial sigma of the simulation guess (default 1; with --method exact or compiled and no "
                        "--x0, the describing-function balances are tried first, without a simulation)")
    g.add_argument("--steps", type=int, default=None,
                   help="initial RK4 steps per shooting interval (default 64; --method compiled: per half period, "
                        "16 for STA and PFSM at rho = 1/2, else 32)")
    g.add_argument("--rtol", type=float, default=1e-10, help="convergence of the step doubling (default 1e-10)")
    g.add_argument("--asymmetric", action="store_true", help="shoot over the whole period (no half-period symmetry)")
    g.add_argument("--method", choices=("shooting", "exact", "compiled"), default="shooting",
                   help="exact: the relay's closed form (FOSMC without boundary layer); compiled: shooting in one "
                        "numba call, from the describing-function balance without --x0 (symmetric orbits, no "
                        "boundary layer; docs/orbits.md)")
    g.add_argument("--hb-floquet", action="store_true",
                   help="harmonic balance's solutions, each with 'stable' from the Floquet multipliers of the exact "
                        "orbit found from it (Loeb's test kept as loeb_stable)")
    c = p.add_argument_group("continuation")
    c.add_argument("--continue", dest="continue_param", default=None, metavar="PARAM", help=CONTINUATION_PARAMETERS)
    c.add_argument("--to", type=float, default=None, help="end value of the continued parameter")
    c.add_argument("--max-points", type=int, default=200, help="at most this many branch points (default 200)")
    c.add_argument("--ds", type=float, default=0.05, help="first (scaled) arclength step (default 0.05)")
    f = p.add_argument_group("forced loop (--alpha > 0)")
    f.add_argument("--lyapunov", action="store_true", help="largest Lyapunov exponent of the stroboscopic map")
    f.add_argument("--iterations", type=int, default=400, help="disturbance periods averaged (default 400)")
    p.add_argument("--plot", default=None, metavar="FILE", help="save the figure (orbit, branch or section)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run_orbit)
    return p


def _guess(args, loop, ctrl):
    if args.guess == "simulation":
        return None
    from ..hb import harmonic_balance

    sol = harmonic_balance(loop, ctrl).predicted()
    if sol is None:
        raise ValueError("--guess hb: harmonic balance predicts no periodic solution for this loop")
    return sol


def _floquet_line(s) -> str:
    f = s.extra["floquet"]
    exact = (f"exact orbit w = {f['frequency']:.6g}, sup|sigma| = {f['amplitude']:.6g}, spectral radius "
             f"{f['spectral_radius']:.4g}") if f["found"] else f"no orbit matched: {f['reason']}"
    return (f"A = {s.amplitude:.6g}  w = {s.frequency:.6g} rad/s: {'stable' if s.stable else 'unstable'} by Floquet, "
            f"{'stable' if s.loeb_stable else 'unstable'} by Loeb; {exact}")


def run_orbit(args: argparse.Namespace) -> int:
    loop, ctrl, dist = loop_from_args(args), controller_from_args(args), disturbance_from_args(args)
    check_plot_file("--plot", args.plot)  # before the search: an orbit can take a while
    if args.lyapunov:
        if dist.alpha <= 0:
            raise ValueError("--lyapunov needs the forced loop: give --alpha > 0")
        from ..orbits import forced_dynamics

        res = forced_dynamics(loop, ctrl, dist, iterations=args.iterations)
        text = (f"forced loop: {res.verdict}; largest Lyapunov exponent {res.exponent:.4g} +- {res.error:.2g} "
                f"1/s; " + ", ".join(f"{k} {e.exponent:.4g} +- {e.error:.2g}" for k, e in res.runs)
                + f"; 0-1 test K = {res.zero_one:.3f}")
    elif dist.alpha > 0:
        raise ValueError("orbits are for the nominal loop (--alpha 0); use --lyapunov for the forced loop")
    elif args.hb_floquet:
        from ..orbits import harmonic_balance_floquet

        res = harmonic_balance_floquet(loop, ctrl)
        text = "\n".join([f"{res.nonlinearity!r}: {len(res.solutions)} HB solution(s)" + ("" if res.exists else
                                                                                            f" ({res.reason})")]
                         + [_floquet_line(s) for s in res.solutions])
    elif args.continue_param is not None:
        if args.to is None:
            raise ValueError("--continue needs --to VALUE")
        from ..orbits import continuation, parameter_family

        fam, p0 = parameter_family(loop, ctrl, args.continue_param)
        res = continuation(fam, p0, args.to, name=args.continue_param, guess=_guess(args, loop, ctrl),
                           ds=args.ds, max_points=args.max_points, symmetric=False if args.asymmetric else None)
        text = (f"branch of {len(res.parameter)} orbits, {args.continue_param} from {res.parameter[0]:.6g} to "
                f"{res.parameter[-1]:.6g} ({res.reason}); special points: "
                + (", ".join(f"{b.kind} at {b.parameter:.10g}" for b in res.bifurcations) or "none"))
    else:
        from ..orbits import orbit

        res = orbit(loop, ctrl, guess=_guess(args, loop, ctrl), symmetric=False if args.asymmetric else None,
                    steps=args.steps, rtol=args.rtol, x0=args.x0, method=args.method)
        text = "\n".join([f"period {res.period:.12g} s (frequency {res.frequency:.12g} rad/s)",
                          f"amplitude sup|sigma| {res.amplitude:.12g}", f"power <dsigma/dt^2> {res.power:.12g}",
                          f"first harmonic {res.first_harmonic:.12g}",
                          "multipliers " + ", ".join(f"{m:.6g}" for m in res.multipliers),
                          f"{'stable' if res.stable else 'unstable'} (spectral radius {res.spectral_radius:.6g}); "
                          f"relative error estimate {max(res.error.values()):.1e} at {res.steps} steps"])
    if args.plot:
        from pathlib import Path

        import matplotlib.pyplot as plt

        Path(args.plot).parent.mkdir(parents=True, exist_ok=True)
        res.plot()
        plt.savefig(args.plot, dpi=120, bbox_inches="tight")
    if args.json:
        print_json(res.to_dict())
    else:
        print(text)
    return 0

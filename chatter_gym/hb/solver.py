r"""General harmonic-balance solver: all solutions of :math:`N(A,\omega)\,W(j\omega) = -1` (000 eq. 8).

Every DF here reduces the complex equation to one real equation in :math:`\omega`:

* real DFs (relay, power-fractional, saturation): :math:`\mathrm{Im}\,W(j\omega) = 0` with
  :math:`\mathrm{Re}\,W < 0` (phase crossovers), then :math:`N(A) = -1/\mathrm{Re}\,W`;
* relay with hysteresis: :math:`\mathrm{Im}\,W(j\omega) = -\pi b/(4M)`, :math:`\mathrm{Re}\,W < 0`;
* super-twisting: :math:`\Psi(\Omega) = 0` (002 eqs. 13-14) in the third quadrant of
  :math:`W(j\omega)` (:math:`\arg W \in (-\pi,-\pi/2)`, 002 proof of Prop. 1).

Writing :math:`W(j\omega) = (R + jI)/Q` with real polynomials :math:`R, I, Q` of :math:`\omega`
(:math:`R + jI = N_W(j\omega)\overline{D_W(j\omega)}`), the first two are *polynomial* equations
(:math:`I = 0`, :math:`I + cQ = 0`), and so is :math:`\Psi = 0` for :math:`\rho = 1/2`:
:math:`4k_2R^2 + \pi c^2k_1^2\,\omega\,I\,|N_W|^2 = 0`. Their positive real roots are all the
candidates, whatever their spacing - no grid can miss them. A scale-free scan on a log grid
(sign changes + ``brentq``; for general :math:`\rho` also refinement at local minima of
:math:`|F|` and geometric tail extension) backs this up. Candidates are polished by Newton on the
complex equation and kept only if :math:`|NW+1| < 10^{-9}`: python-control's absolute
determinant threshold (:math:`10^{-8}`), which loses the relay cycle of :math:`1/(s(\mu s+1)^2)`
from :math:`\mu \le 0.001` on (at :math:`\mu = 0.01` it still finds it on some grids, off by
:math:`10^{-4}` to :math:`7\cdot10^{-4}`; the result depends on the grid: ``benchmarks/bench_hb.py``),
has no counterpart here.

Roots next to an end :math:`\omega_b` of the admissible region are found in the distance
:math:`\delta = |\omega/\omega_b - 1|` instead (``EDGE_RTOL``, :func:`_edge_solutions`): as the STA's
:math:`k_1` grows or :math:`k_2` falls, its root tends to the phase crossover like
:math:`\delta \propto k_2/k_1^2` (:math:`10^{-20}` at :math:`k_1 = 10^{10}` on paper 000's loop), far
below what :math:`\omega` itself resolves, while :math:`A` grows like :math:`k_1^2`. Such a solution's
``frequency`` is :math:`\omega_b` to double precision and ``extra["boundary_distance"]`` is
:math:`\delta`.

Stability (Loeb criterion, generalised to frequency-dependent DFs as in 002 Prop. 2): perturbing
:math:`N(A+\Delta a, s)\,W(s) = -1` at :math:`s = j\Omega` gives

.. math:: \frac{d(\Delta\sigma + j\Delta\Omega)}{d\Delta a}
          = \frac{-\partial N/\partial A}{\partial N/\partial s + N\,\partial\ln W/\partial s},

whose real part is ``stability_index`` (stable if < 0); this is 002 eq. (15) with
:math:`h_1 = -\partial N/\partial A` and :math:`h_2 = \partial N/\partial s = -j\,\partial N/\partial\omega`.
It is the only test this package runs (``stability_test = "loeb"``): it sees the amplitude of the
assumed harmonic only, not the loop's other modes. The Floquet multipliers of the exact orbit are
:func:`chatter_gym.orbits.floquet_check` (``chatter-gym hb --floquet``), outside this package
because the shooting runs the simulator, which imports HB.
"""

from __future__ import annotations

import cmath
import math

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from ..params import Loop, TransferFunction
from ..validation import check_positive
from .describing_functions import DescribingFunction, describing_function
from .polynomials import jw_parts, padd, positive_roots
from .relay_orbit import relay_orbits
from .results import HarmonicBalanceResult, PeriodicSolution

__all__ = ["harmonic_balance", "stability_index", "as_transfer_function", "BALANCE_TOL", "EDGE_RTOL"]

BALANCE_TOL = 1e-9  # every returned solution satisfies |N W + 1| < BALANCE_TOL
#: Solutions closer than this (relative) to an end of the admissible region are found by the edge
#: search, in the distance to that end: the polynomial's roots and the w grid resolve w itself, and
#: a root at w_b (1 - 1e-20) (the STA at k1 = 1e10, 002's Psi near arg W = -pi) is w_b in floating point.
EDGE_RTOL = 1e-8
#: The distances the edge search samples (one per half decade); below 1e-300 W's offsets are denormal.
_EDGE_LOG_DELTAS = np.log(10.0) * np.arange(-300.0, math.log10(EDGE_RTOL) + 0.25, 0.5)


def as_transfer_function(obj, name: str = "loop_or_W") -> TransferFunction:
    """``Loop`` -> ``loop.W``; anything ``TransferFunction.from_any`` accepts -> TransferFunction."""
    return obj.W if isinstance(obj, Loop) else TransferFunction.from_any(obj, name)


class _Problem:
    """One loop W and one DF: reduced equation F(w) = 0, its polynomial form, amplitude recovery."""

    def __init__(self, W: TransferFunction, df: DescribingFunction):
        self.W, self.df = W, df
        self.num, self.den = np.asarray(W.num), np.asarray(W.den)
        self.dnum, self.dden = np.polyder(self.num), np.polyder(self.den)
        mags = np.abs(np.concatenate([W.poles(), W.zeros()]))
        mags = mags[mags > 0]
        self.w0 = float(np.exp(np.mean(np.log(mags)))) if mags.size else 1.0
        self.wlo = float(mags.min()) * 1e-3 if mags.size else 1e-3
        self.whi = float(mags.max()) * 1e3 if mags.size else 1e3
        Nr, Ni = jw_parts(self.num, self.w0)
        Dr, Di = jw_parts(self.den, self.w0)
        pa, pm = padd, np.convolve  # plain convolve: np.polymul's poly1d trimming is slower
        self.R = pa(pm(Nr, Dr), pm(Ni, Di))      # Re(N conj D)
        self.I = pa(pm(Ni, Dr), -pm(Nr, Di))     # Im(N conj D)
        self.Q = pa(pm(Dr, Dr), pm(Di, Di))      # |D|^2
        self.NN = pa(pm(Nr, Nr), pm(Ni, Ni))     # |N|^2

    def Wjw(self, w):
        s = 1j * np.asarray(w, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):  # a pole on the jw axis: inf, refused by callers
            return np.polyval(self.num, s) / np.polyval(self.den, s)

    def dlogW(self, w):
        s = 1j * w
        return np.polyval(self.dnum, s) / np.polyval(self.num, s) - np.polyval(self.dden, s) / np.polyval(self.den, s)

    def boundaries(self) -> list[float]:
        """Where the admissible region (Re W < 0; for STA also Im W < 0) can begin or end."""
        return sorted(w for w, _ in self.boundary_parts())

    def boundary_parts(self) -> list[tuple[float, str]]:
        """Each boundary and the part of W(jw) that vanishes there ("real" or "imag")."""
        out = [(self.w0 * x, "real") for x in positive_roots(self.R)]
        if self.df.imag_boundary:
            out += [(self.w0 * x, "imag") for x in positive_roots(self.I)]
        return out

    def polynomial(self):
        """Polynomial in x = w/w0 whose positive roots contain every solution, or None."""
        return self.df.balance_polynomial(self.R, self.I, self.Q, self.NN, self.w0)

    def F(self, w):
        """Scale-free reduced function (NaN where inadmissible)."""
        w = np.asarray(w, dtype=float)
        Wj = self.Wjw(w)
        with np.errstate(all="ignore"):
            return self.df.reduced(Wj, w)

    def amplitude(self, w: float) -> float | None:
        Wj = complex(self.Wjw(w))
        if Wj.real >= 0:
            return None
        return self.df.amplitude_at(Wj, w)

    def polish(self, A: float, w: float):
        """Newton on the complex balance in (log A, log w); returns the best (A, w, residual)."""
        df, best = self.df, (A, w, math.inf)
        for _ in range(40):
            if A <= df.min_amplitude or not (math.isfinite(A) and math.isfinite(w)) or w <= 0:
                break
            Wj = complex(self.Wjw(w))
            N = complex(df(A, w))
            G = N * Wj + 1
            if abs(G) < best[2]:
                best = (A, w, abs(G))
            if abs(G) < 1e-15:
                break
            GA = complex(df.dA(A, w)) * Wj * A
            Gw = (complex(df.dw(A, w)) * Wj + N * Wj * complex(self.dlogW(w)) * 1j) * w
            J = np.array([[GA.real, Gw.real], [GA.imag, Gw.imag]])
            try:
                step = np.linalg.solve(J, [-G.real, -G.imag])
            except np.linalg.LinAlgError:
                break
            step *= min(1.0, 0.5 / max(np.max(np.abs(step)), 1e-300))  # trust region in log space
            A, w = A * math.exp(step[0]), w * math.exp(step[1])
        return best

    def stability(self, A: float, w: float) -> float:
        df = self.df
        N = complex(df(A, w))
        lam = -complex(df.dA(A, w)) / (complex(df.ds(A, w)) + N * complex(self.dlogW(w)))  # eq. (15)
        return lam.real


def _brackets(P: _Problem, refine: bool, known=()) -> list[float]:
    """Roots of P.F by sign changes on an adaptive log grid (safety net / general rho); a bracket that
    already holds a ``known`` (polynomial) root is not solved again."""
    known = np.asarray(sorted(known))
    bnd = P.boundaries()
    lo = min([P.wlo] + [b / 10 for b in bnd])
    hi = max([P.whi] + [b * 10 for b in bnd])
    grid = [np.geomspace(lo, hi, int(30 * math.log10(hi / lo)) + 2)]
    for b in bnd:  # points hugging each admissibility boundary, where STA's F diverges
        grid.append(b * (1 + np.array([-1, 1])[:, None] * 10.0 ** -np.arange(2, 12, 2)).ravel())
    deg = max(len(P.den), 2)
    # geometric tails: beyond all corners W ~ K s^-r, F is monotone in log w, at most one more root
    top = min(1e250 ** (1.0 / deg), hi * 1e40)
    bot = max(1e-250 ** (1.0 / deg), lo * 1e-40)
    grid += [np.geomspace(hi, top, 81), np.geomspace(bot, lo, 81)]
    w = np.unique(np.concatenate(grid))
    w = w[(w > 0) & np.isfinite(w)]
    f = P.F(w)
    roots = []

    def add(a, b):
        if known.size and np.any((known >= a * (1 - 1e-9)) & (known <= b * (1 + 1e-9))):
            return
        try:
            roots.append(brentq(P.F, a, b, xtol=1e-300, rtol=1e-15, maxiter=200))
        except (ValueError, RuntimeError):
            pass

    ok = np.isfinite(f)
    for i in np.flatnonzero(ok[:-1] & ok[1:] & (np.sign(f[:-1]) * np.sign(f[1:]) <= 0)):
        add(w[i], w[i + 1])
    if refine:  # a touching pair of roots inside one cell: look at every local minimum of |F|
        for i in range(1, len(w) - 1):
            if ok[i - 1] and ok[i] and ok[i + 1] and abs(f[i]) < abs(f[i - 1]) and abs(f[i]) < abs(f[i + 1]):
                sg = np.sign(f[i])
                r = minimize_scalar(lambda u: sg * P.F(math.exp(u)), method="bounded",
                                    bounds=(math.log(w[i - 1]), math.log(w[i + 1])), options={"xatol": 1e-12})
                if r.fun < 0:
                    add(w[i - 1], math.exp(r.x))
                    add(math.exp(r.x), w[i + 1])
    return roots


def _edge_solutions(P: _Problem) -> list[tuple[float, float, float]]:
    r"""``(A, w, delta)`` of the roots of F within ``EDGE_RTOL`` of a boundary :math:`w_b`, with
    :math:`w = w_b(1 \pm \delta)`.

    Near :math:`w_b`, :math:`W(j w_b e^t) \approx W_b + t\,dW/dt` with the part of :math:`W_b` that
    vanishes at :math:`w_b` set to exactly 0: evaluated in floating point it is rounding noise
    (~1e-16 of :math:`|W|`), larger than the offset a root at :math:`\delta = 10^{-20}` needs. In this
    linear form F is resolved down to :math:`\delta = 10^{-300}`, and it is solved in
    :math:`\ln\delta`. The error of the linear form is :math:`O(\delta)` relative, below
    ``EDGE_RTOL``; the Newton polish and the residual check on the true :math:`W` follow as for
    every candidate.
    """
    out = []
    for wb, part in P.boundary_parts():
        with np.errstate(all="ignore"):  # a boundary at a pole or zero on the jw axis: skipped below
            Wb = complex(P.Wjw(wb))
            dW = 1j * wb * Wb * complex(P.dlogW(wb))  # dW/d(ln w) at w_b
        if not (cmath.isfinite(Wb) and cmath.isfinite(dW)):
            continue
        W0 = complex(0.0, Wb.imag) if part == "real" else complex(Wb.real, 0.0)

        for side in (-1.0, 1.0):
            def F(u, side=side):
                d = np.exp(u)
                with np.errstate(all="ignore"):
                    return P.df.reduced(np.asarray(W0 + side * d * dW), wb * (1 + side * d))

            f = F(_EDGE_LOG_DELTAS)
            ok = np.isfinite(f)
            for i in np.flatnonzero(ok[:-1] & ok[1:] & (np.sign(f[:-1]) * np.sign(f[1:]) <= 0)):
                try:
                    u = brentq(lambda x: float(F(x)), _EDGE_LOG_DELTAS[i], _EDGE_LOG_DELTAS[i + 1],
                               xtol=1e-12, rtol=1e-15, maxiter=200)
                except (ValueError, RuntimeError):
                    continue
                d = math.exp(u)
                Wl, w = W0 + side * d * dW, wb * (1 + side * d)
                A = P.df.amplitude_at(Wl, w) if Wl.real < 0 else None
                if A is not None:
                    out.append((A, w, d))
    return out


def _no_solution_reason(P: _Problem) -> str:
    r = P.W.relative_degree
    crossings = [w for w in (P.w0 * x for x in positive_roots(P.I)) if complex(P.Wjw(w)).real < 0]
    reason = P.df.no_solution_reason(r, crossings)
    if reason is not None:
        return reason
    low = " (< 3: the phase of W never reaches -180 deg, sliding without finite-frequency chattering)" if r < 3 else ""
    return f"W(jw) never crosses the negative real axis; relative degree {r}{low}"


def stability_index(loop_or_W, controller_or_df, A: float, w: float, constant: str = "exact") -> float:
    r"""002 eq. (15) / Loeb: :math:`\mathrm{Re}\,d\Delta\sigma/d\Delta a` at any (A, w) (stable if < 0)."""
    P = _Problem(as_transfer_function(loop_or_W), describing_function(controller_or_df, constant))
    return P.stability(check_positive("A", A), check_positive("w", w))


def harmonic_balance(loop_or_W, controller_or_df, method: str = "df", *, constant: str = "exact",
                     scan: bool | None = None) -> HarmonicBalanceResult:
    r"""All periodic solutions of the loop ``loop_or_W`` closed by ``controller_or_df``.

    Parameters
    ----------
    loop_or_W : Loop, TransferFunction, (num, den), scipy.signal LTI or python-control TransferFunction
    controller_or_df : FirstOrderSMC, SuperTwisting, PowerFractional or DescribingFunction
    method : {"df", "exact"}
        ``"exact"`` (FOSMC / relay DFs only) computes the exact symmetric relay orbits
        (:func:`chatter_gym.hb.relay_orbit.relay_orbits`).
    constant : {"exact", "paper"}
        Gamma-function constant of the power DFs (see :mod:`.describing_functions`).
    scan : bool or None
        Run the log-grid scan in addition to the polynomial roots. Default ``None``: only when the
        equation has no polynomial form (general rho); the polynomial's positive roots are every
        candidate already (the hypothesis test checks this against a dense brute-force scan).

    Returns
    -------
    HarmonicBalanceResult
        ``solutions`` (every :class:`~chatter_gym.hb.results.PeriodicSolution`, by frequency),
        ``predicted()`` (the stable one of largest amplitude) and ``reason`` when there is none.
        ``stable`` is Loeb's criterion (``stability_test="loeb"``) for ``"df"`` and the Floquet
        verdict for ``"exact"``; :func:`chatter_gym.orbits.floquet_check` gives ``"df"`` solutions
        the Floquet verdict.

    See Also
    --------
    chatter_gym.hb.describing_functions.describing_function : the DF of each controller.
    chatter_gym.hb.relay_orbit.relay_orbits : the exact relay orbits (``method="exact"``).

    Examples
    --------
    Paper 000's Table II loop, :math:`W = 1/(s(\mu s+1)^2)` with :math:`\mu = 0.01` and the STA gains
    :math:`k_1 = 2.127\sqrt\Delta`, :math:`k_2 = 1.1\Delta` for :math:`\Delta = 10` (the paper prints
    :math:`A = 5.602\cdot10^{-3}`, :math:`\omega = 70.711`, :math:`P = 7.846\cdot10^{-2}` with its
    rounded constant):

    >>> import math
    >>> from chatter_gym import FirstOrderSMC, Loop, SuperTwisting
    >>> loop = Loop.second_order_actuator(mu=0.01)
    >>> s = harmonic_balance(loop, SuperTwisting(k1=2.127 * math.sqrt(10), k2=11.0)).predicted()
    >>> print(f"A={s.amplitude:.4g} w={s.frequency:.5g} P={s.power:.4g} stable={s.stable}")
    A=0.005602 w=70.712 P=0.07847 stable=True

    The relay's describing function and its exact orbit (FOSMC, :math:`M = 1.1`; 000 eqs. 12-14 give
    :math:`A = 2M\mu/\pi`, :math:`\omega = 1/\mu`):

    >>> for method in ("df", "exact"):
    ...     s = harmonic_balance(loop, FirstOrderSMC(M=1.1), method=method).predicted()
    ...     print(f"{method}: A={s.amplitude:.4g} w={s.frequency:.4g}")
    df: A=0.007003 w=100
    exact: A=0.007241 w=97.8
    """
    W = as_transfer_function(loop_or_W)
    if method not in ("df", "exact"):
        raise ValueError(f"method must be 'df' or 'exact', got {method!r}")
    df = describing_function(controller_or_df, constant)
    if method == "exact":
        relay = df.exact_relay()
        if relay is not None:
            return relay_orbits(W, *relay)
        raise ValueError("method='exact' is available only for the relay (FirstOrderSMC without boundary "
                         f"layer), got {controller_or_df!r}")
    P = _Problem(W, df)
    poly = P.polynomial()
    cands = [P.w0 * x for x in positive_roots(poly)] if poly is not None else []
    if poly is None or scan:
        cands += _brackets(P, refine=poly is None, known=cands)
    # the edge search's solutions first: where the grid's or the polynomial's copy of a root next to
    # a boundary is also found, the edge search's (with its distance) is the one kept
    starts = [(A, w, {"boundary_distance": d}) for A, w, d in _edge_solutions(P)]
    starts += [(P.amplitude(w), w, {}) for w in sorted(cands)]
    sols: list[PeriodicSolution] = []
    for A, w, extra in starts:
        if A is None or not math.isfinite(A) or A <= df.min_amplitude:
            continue
        A, w, res = P.polish(A, w)
        if res >= BALANCE_TOL or any(abs(w - s.frequency) <= 1e-9 * w and abs(A - s.amplitude) <= 1e-9 * A
                                     for s in sols):
            continue
        lam = P.stability(A, w)
        sols.append(PeriodicSolution(A, w, A * A * w * w / 2, bool(lam < 0), lam, res, "df", extra,  # eq. (10)
                                     loeb_stable=bool(lam < 0)))
    sols.sort(key=lambda s: s.frequency)
    return HarmonicBalanceResult(W, df, "df", tuple(sols), "" if sols else _no_solution_reason(P))

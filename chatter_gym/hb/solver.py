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
determinant threshold, which loses the relay cycle of :math:`1/(s(\mu s+1)^2)` for
:math:`\mu \le 0.01`, has no counterpart here.

Stability (Loeb criterion, generalised to frequency-dependent DFs as in 002 Prop. 2): perturbing
:math:`N(A+\Delta a, s)\,W(s) = -1` at :math:`s = j\Omega` gives

.. math:: \frac{d(\Delta\sigma + j\Delta\Omega)}{d\Delta a}
          = \frac{-\partial N/\partial A}{\partial N/\partial s + N\,\partial\ln W/\partial s},

whose real part is ``stability_index`` (stable if < 0); this is 002 eq. (15) with
:math:`h_1 = -\partial N/\partial A` and :math:`h_2 = \partial N/\partial s = -j\,\partial N/\partial\omega`.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from ..params import FirstOrderSMC, Loop, TransferFunction, check_positive
from .describing_functions import (
    DescribingFunction,
    IdealRelay,
    RelayWithHysteresis,
    Saturation,
    SuperTwistingDF,
    describing_function,
)
from .relay_orbit import relay_orbits
from .results import HarmonicBalanceResult, PeriodicSolution

__all__ = ["harmonic_balance", "stability_index", "as_transfer_function", "BALANCE_TOL"]

BALANCE_TOL = 1e-9  # every returned solution satisfies |N W + 1| < BALANCE_TOL


def as_transfer_function(obj, name: str = "loop_or_W") -> TransferFunction:
    """``Loop`` -> ``loop.W``; anything ``TransferFunction.from_any`` accepts -> TransferFunction."""
    return obj.W if isinstance(obj, Loop) else TransferFunction.from_any(obj, name)


def _jw_parts(p, w0):
    """Real and imaginary parts of p(j w0 x) as polynomials in x (highest power first)."""
    a = np.asarray(p, dtype=float)[::-1]
    k = np.arange(a.size)
    c = a * w0 ** k
    re = np.where(k % 4 == 0, c, np.where(k % 4 == 2, -c, 0.0))
    im = np.where(k % 4 == 1, c, np.where(k % 4 == 3, -c, 0.0))
    return re[::-1], im[::-1]


def _padd(a, b):
    """Sum of two polynomials (highest power first) of possibly different lengths."""
    a, b = (a, b) if len(a) >= len(b) else (b, a)
    out = np.array(a, dtype=float)
    out[len(a) - len(b):] += b
    return out


def _positive_roots(p) -> list[float]:
    p = np.asarray(p, dtype=float)
    nz = np.flatnonzero(p)
    if nz.size <= 1:
        return []
    p = p[nz[0]:nz[-1] + 1]  # drop leading zeros and the roots at x = 0
    p = p / np.max(np.abs(p))
    r = np.roots(p)
    # loose imaginary tolerance: a double root splits into a pair ~sqrt(eps) off the axis; every
    # candidate is verified by the Newton polish, so a loose filter can only add, never lose
    keep = (r.real > 0) & (np.abs(r.imag) <= 1e-5 * np.abs(r))
    return sorted(float(x) for x in r.real[keep])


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
        Nr, Ni = _jw_parts(self.num, self.w0)
        Dr, Di = _jw_parts(self.den, self.w0)
        pa, pm = _padd, np.convolve  # plain convolve: np.polymul's poly1d trimming costs 10x more
        self.R = pa(pm(Nr, Dr), pm(Ni, Di))      # Re(N conj D)
        self.I = pa(pm(Ni, Dr), -pm(Nr, Di))     # Im(N conj D)
        self.Q = pa(pm(Dr, Dr), pm(Di, Di))      # |D|^2
        self.NN = pa(pm(Nr, Nr), pm(Ni, Ni))     # |N|^2

    def Wjw(self, w):
        s = 1j * np.asarray(w, dtype=float)
        return np.polyval(self.num, s) / np.polyval(self.den, s)

    def dlogW(self, w):
        s = 1j * w
        return np.polyval(self.dnum, s) / np.polyval(self.num, s) - np.polyval(self.dden, s) / np.polyval(self.den, s)

    def boundaries(self) -> list[float]:
        """Where the admissible region (Re W < 0; for STA also Im W < 0) can begin or end."""
        xs = _positive_roots(self.R)
        if isinstance(self.df, SuperTwistingDF):
            xs += _positive_roots(self.I)
        return sorted(self.w0 * x for x in xs)

    def polynomial(self):
        """Polynomial in x = w/w0 whose positive roots contain every solution, or None."""
        df = self.df
        if isinstance(df, SuperTwistingDF):
            if abs(df.rho - 0.5) > 1e-15:
                return None
            t = np.convolve(np.convolve([df.c ** 2 * df.k1 ** 2 * math.pi * self.w0, 0.0], self.I), self.NN)
            return _padd(4 * df.k2 * np.convolve(self.R, self.R), t)
        if isinstance(df, RelayWithHysteresis):
            return _padd(self.I, math.pi * df.b / (4 * df.M) * self.Q)
        return self.I

    def F(self, w):
        """Scale-free reduced function (NaN where inadmissible)."""
        w = np.asarray(w, dtype=float)
        Wj = self.Wjw(w)
        df = self.df
        with np.errstate(all="ignore"):
            if isinstance(df, SuperTwistingDF):
                V = 1.0 / Wj
                ok = (V.real < 0) & (V.imag > 0)
                # log of a_y from Im (eq. 14) minus log of a_y from Re: the log of eq. (13)'s ratio
                f = np.log(4 * df.k2 / (math.pi * w * V.imag)) - np.log(df.c * df.k1 / -V.real) / (1 - df.rho)
                return np.where(ok, f, np.nan)
            if isinstance(df, RelayWithHysteresis):
                c = math.pi * df.b / (4 * df.M)
                return np.where(Wj.real < 0, (Wj.imag + c) / (np.abs(Wj) + c), np.nan)
            return np.where(Wj.real < 0, Wj.imag / np.abs(Wj), np.nan)

    def amplitude(self, w: float) -> float | None:
        Wj = complex(self.Wjw(w))
        df = self.df
        if Wj.real >= 0:
            return None
        if isinstance(df, SuperTwistingDF):
            V = 1 / Wj
            return 4 * df.k2 / (math.pi * w * V.imag) if V.imag > 0 else None  # eq. (14)
        if isinstance(df, RelayWithHysteresis):
            return math.hypot(4 * df.M * Wj.real / math.pi, df.b)
        g = 1.0 / abs(Wj)
        if isinstance(df, Saturation) and g >= df.M / df.eps:
            return None  # k |W| <= 1: the loop is stable in the linear zone at this crossover
        return df.gain_inverse(g)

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


def _no_solution_reason(P: _Problem) -> str:
    r = P.W.relative_degree
    df = P.df
    if isinstance(df, SuperTwistingDF):
        need = " (002 Prop. 1 needs relative degree >= 2)" if r < 2 else ""
        return f"Psi(Omega) = 0 (002 eq. 13) has no root with arg W in (-pi, -pi/2); relative degree {r}{need}"
    if isinstance(df, RelayWithHysteresis) and df.b > 0:
        return f"W(jw) never meets the line Im = -pi b/(4M) with Re W < 0 (relative degree {r})"
    crossings = [w for w in (P.w0 * x for x in _positive_roots(P.I)) if complex(P.Wjw(w)).real < 0]
    if isinstance(df, Saturation) and crossings:
        return "every phase crossover has (M/eps)|W(jw)| <= 1: the loop is stable in the linear zone"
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
    """
    W = as_transfer_function(loop_or_W)
    if method not in ("df", "exact"):
        raise ValueError(f"method must be 'df' or 'exact', got {method!r}")
    df = describing_function(controller_or_df, constant)
    if method == "exact":
        if isinstance(controller_or_df, FirstOrderSMC) and controller_or_df.boundary_layer == 0:
            return relay_orbits(W, controller_or_df.M, controller_or_df.hysteresis)
        if isinstance(df, (IdealRelay, RelayWithHysteresis)) and not isinstance(controller_or_df, FirstOrderSMC):
            return relay_orbits(W, df.M, getattr(df, "b", 0.0))
        raise ValueError("method='exact' is available only for the relay (FirstOrderSMC without boundary "
                         f"layer), got {controller_or_df!r}")
    P = _Problem(W, df)
    poly = P.polynomial()
    cands = [P.w0 * x for x in _positive_roots(poly)] if poly is not None else []
    if poly is None or scan:
        cands += _brackets(P, refine=poly is None, known=cands)
    sols: list[PeriodicSolution] = []
    for w in sorted(cands):
        A = P.amplitude(w)
        if A is None or not math.isfinite(A) or A <= df.min_amplitude:
            continue
        A, w, res = P.polish(A, w)
        if res >= BALANCE_TOL or any(abs(w - s.frequency) <= 1e-9 * w and abs(A - s.amplitude) <= 1e-9 * A
                                     for s in sols):
            continue
        lam = P.stability(A, w)
        sols.append(PeriodicSolution(A, w, A * A * w * w / 2, bool(lam < 0), lam, res, "df"))  # eq. (10)
    return HarmonicBalanceResult(W, df, "df", tuple(sols), "" if sols else _no_solution_reason(P))

r"""Exact symmetric periodic orbits of the relay loop (FOSMC, with or without hysteresis), in closed form.

For a strictly proper :math:`W(s) = C(sI-A)^{-1}B_u` and :math:`u = -M\,\mathrm{sign}\,\sigma` with
hysteresis :math:`b \ge 0`, the loop is linear with a constant input between switches. A symmetric
orbit of half period :math:`h` starts where :math:`\sigma` rises through :math:`+b` (the control
switches to :math:`-M`) and ends where it falls through :math:`-b` at :math:`z(h) = -z_0`. With
:math:`\Phi(h) = e^{Ah}` and :math:`\Gamma(h) = \int_0^h e^{A\tau}d\tau`,

.. math:: z_0(h) = M\,(I + \Phi(h))^{-1}\Gamma(h) B_u, \qquad f(h) = C z_0(h) - b = 0,

subject to :math:`\dot\sigma(0^-) > 0` and :math:`\sigma(t) > -b` on :math:`(0, h)` (Tsypkin's locus in
the time domain). Newton on :math:`f` uses :math:`z_0'(h) = (I + \Phi)^{-1}(M \Phi B_u - A \Phi z_0)`.
The other quantities are closed forms too:

* the amplitude :math:`\sup|\sigma|`: the largest point of a grid over the half period, then Newton
  on :math:`\dot\sigma = 0` from it;
* the power :math:`\langle\dot\sigma^2\rangle`: Van Loan's block exponential of a quadratic form, in
  pieces of length :math:`\le 1/\|A\|_1`, with :math:`\dot\sigma = c\,[z; 1]` scaled to :math:`|c| = 1`
  (a fast actuator's large :math:`c` otherwise costs digits in the squarings);
* the first harmonic of :math:`\sigma`, :math:`4M|W(j\omega)|/\pi` (a symmetric square wave through :math:`W`);
* the multipliers of the half-period map :math:`-S\,\Phi(h)`, with the saltation matrix
  :math:`S = I + (f^+ - f^-)C/(Cf^-)` and :math:`f^\mp = Az_0 \pm MB_u` the field just before and after
  the switch; the trivial multiplier 1 along the flow is dropped, the orbit is stable iff the others
  lie inside the unit circle (those of the full period are their squares).

The matrix exponential is :func:`~chatter_gym.hb.dense.expm_pade6`, in numba, so that one orbit is a
few dozen small exponentials in one call (:func:`relay_core`). :func:`relay_orbits` finds every
orbit of a loop by bracketing :math:`f` on a log grid of half periods, in a realisation of
:math:`W` whose time is scaled by the geometric mean :math:`w_0` of its corner frequencies and
whose matrix is balanced, so that one code path is well conditioned over many decades of :math:`\mu`;
:mod:`chatter_gym.orbits` solves the same closed form from one start in the simulator's coordinates.

>>> from chatter_gym.params import Loop
>>> (s,) = relay_orbits(Loop.second_order_actuator(0.1), 66.0).solutions
>>> print(f"w = {s.frequency:.5f} rad/s, A = {s.amplitude:.5f}, stable: {s.stable}")
w = 9.78010 rad/s, A = 4.34487, stable: True
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from scipy.optimize import brentq

from ..params import Loop, TransferFunction, check_positive
from .dense import dot, expm_apply, expm_pade6, matmul, matvec, norm1, solve
from .describing_functions import IdealRelay, RelayWithHysteresis
from .results import HarmonicBalanceResult, PeriodicSolution

__all__ = ["relay_orbits", "relay_core", "ORBIT", "NOT_CONVERGED", "NOT_VALID"]

#: :func:`relay_core`'s status: an orbit; Newton did not converge; it converged to no valid orbit
ORBIT, NOT_CONVERGED, NOT_VALID = 0, 1, 2


@njit(cache=True, error_model="numpy")
def _half_period(A, Bu, C, M, b, h):
    """(z0(h), f(h), f'(h), Phi(h)) of the symmetric orbit's condition (module docstring)."""
    n = A.shape[0]
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n] = A * h
    aug[:n, n] = Bu * h
    E = expm_pade6(aug)
    Phi = np.ascontiguousarray(E[:n, :n])
    K = np.eye(n) + Phi
    z0 = solve(K, (M * E[:n, n]).reshape(n, 1))[:, 0].copy()  # M Gamma(h) Bu
    dz0 = solve(K, (M * matvec(Phi, Bu) - matvec(A, matvec(Phi, z0))).reshape(n, 1))[:, 0].copy()
    return z0, dot(C, z0) - b, dot(C, dz0), Phi


@njit(cache=True, error_model="numpy")
def _newton(A, Bu, C, M, b, h0, maxiter):
    """Newton on f(h) from h0 (steps limited to a factor 2): (h, iterations, last |dh| / h), h = NaN
    if it does not converge. Beside a fold f has a near-double root: there the steps stall at
    rounding (~1e-12 of h) instead of reaching 1e-15, and the iteration stops after three steps that
    no longer shrink, at the point of least |f|."""
    h, rel, prev = h0, np.inf, np.inf
    best_h, best_f, stalled = math.nan, np.inf, 0
    for it in range(1, maxiter + 1):
        _, f, df, _ = _half_period(A, Bu, C, M, b, h)
        if not (math.isfinite(f) and math.isfinite(df)) or df == 0.0:
            return math.nan, it, rel
        if abs(f) < best_f:
            best_h, best_f = h, abs(f)
        step = -f / df
        step = min(max(step, -0.5 * h), h)
        h += step
        prev, rel = rel, abs(step) / h
        if rel < 1e-15:
            return h, it, rel
        stalled = stalled + 1 if rel < 1e-10 and rel > 0.7 * prev else 0
        if stalled >= 3:
            return best_h, it, rel
    return (best_h if rel < 1e-10 else math.nan), maxiter, rel


@njit(cache=True, error_model="numpy")
def _amplitude(A, Bu, C, M, z0, h, n_grid):
    """sup |sigma| over the half period (the other half is its mirror): the grid's largest point,
    then Newton on sigma' = C(A z - M Bu) = 0 from it; and the grid's least sigma + b (validity)."""
    n = A.shape[0]
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n] = A
    aug[:n, n] = -M * Bu
    step = expm_pade6(aug * (h / n_grid))
    z = np.append(z0, 1.0)
    best, k_best, least = abs(dot(C, z0)), 0, np.inf
    z_best = z.copy()
    for k in range(1, n_grid):
        z = matvec(step, z)
        s = dot(C, z)
        least = min(least, s)
        if abs(s) > best:
            best, k_best = abs(s), k
            z_best[:] = z
    dt_total = 0.0  # Newton on sigma'(t) = 0 near the grid's maximum, from its state there
    for _ in range(30):
        x = expm_apply(aug, z_best, dt_total)
        f = matvec(A, x) - M * Bu
        d1 = dot(C, f)
        d2 = dot(C, matvec(A, f))
        if d2 == 0.0:
            break
        dt = -d1 / d2
        if abs(dt_total + dt) > h / n_grid:
            break
        dt_total += dt
        if abs(dt) < 1e-15 * h:
            break
    t = k_best * h / n_grid + dt_total
    if 0.0 <= t <= h:
        best = max(best, abs(dot(C, expm_apply(aug, z_best, dt_total))))
    return best, least


@njit(cache=True, error_model="numpy")
def _power(A, Bu, C, M, z0, h):
    """<sigma'^2> over the half period: Van Loan's block exponential, in pieces of length <= 1/||A||,
    for sigma' = c [x; 1] scaled to |c| = 1 (and the integral by |c|^2 after)."""
    n = A.shape[0]
    m = n + 1
    Ab = np.zeros((m, m))
    Ab[:n, :n] = A
    Ab[:n, n] = -M * Bu
    c = np.zeros(m)
    for j in range(n):
        c[j] = dot(C, np.ascontiguousarray(A[:, j]))
    c[n] = -M * dot(C, Bu)
    size = math.sqrt(dot(c, c))
    if size == 0.0:  # sigma' = 0 on the whole arc
        return 0.0
    c = c / size
    norm = norm1(A)
    k = max(1, int(math.ceil(h * norm)))
    VL = np.zeros((2 * m, 2 * m))
    VL[:m, :m] = -Ab.T * (h / k)
    VL[:m, m:] = np.outer(c, c) * (h / k)
    VL[m:, m:] = Ab * (h / k)
    F = expm_pade6(VL)
    E = np.ascontiguousarray(F[m:, m:])
    G = matmul(np.ascontiguousarray(E.T), np.ascontiguousarray(F[:m, m:]))
    z = np.append(z0, 1.0)
    total = 0.0
    for _ in range(k):
        total += dot(z, matvec(G, z))
        z = matvec(E, z)
    return total / h * size * size


@njit(cache=True, error_model="numpy")
def _gain(A, Bu, C, w):
    """|W(jw)| = |C (jwI - A)^-1 Bu|, from the real form [[-A, -wI], [wI, -A]] [xr; xi] = [Bu; 0]."""
    n = A.shape[0]
    K = np.zeros((2 * n, 2 * n))
    K[:n, :n] = -A
    K[n:, n:] = -A
    rhs = np.zeros((2 * n, 1))
    rhs[:n, 0] = Bu
    for i in range(n):
        K[i, n + i] = -w
        K[n + i, i] = w
    x = solve(K, rhs)[:, 0].copy()
    return math.hypot(dot(C, x[:n]), dot(C, x[n:]))


@njit(cache=True, error_model="numpy")
def _orbit_at(A, Bu, C, M, b, h, n_grid):
    """The orbit of half period h, a root of f: (status, z0, amplitude, power, first harmonic,
    half-period multipliers without the trivial one); status :data:`NOT_VALID` if sigma is not rising
    at the section or switches before h."""
    n = A.shape[0]
    none = np.zeros(n - 1, dtype=np.complex128)
    z0, _, _, Phi = _half_period(A, Bu, C, M, b, h)
    amp, least = _amplitude(A, Bu, C, M, z0, h, n_grid)
    Az = matvec(A, z0)
    fm, fp = Az + M * Bu, Az - M * Bu  # the field just before the switch at z0 (u = +M) and just after
    if not dot(C, fm) > 0 or least < -b - 1e-9 * amp:  # sigma not rising at the section, or an earlier switch
        return NOT_VALID, z0, amp, math.nan, math.nan, none
    power = _power(A, Bu, C, M, z0, h)
    first = 4 * M * _gain(A, Bu, C, math.pi / h) / math.pi
    S = np.outer(fp - fm, C) / dot(C, fm)
    for i in range(n):
        S[i, i] += 1.0
    J = -matmul(S, Phi)  # the half-period map's Jacobian at -z0 = z(h), mirrored
    lam = np.linalg.eigvals(J.astype(np.complex128))
    trivial = np.argmin(np.abs(lam - 1.0))  # the one along the flow
    half = np.empty(n - 1, dtype=np.complex128)
    j = 0
    for i in range(n):
        if i != trivial:
            half[j] = lam[i]
            j += 1
    return ORBIT, z0, amp, power, first, half


@njit(cache=True, error_model="numpy")
def relay_core(A, Bu, C, M, b, h0, maxiter, n_grid):
    """The whole orbit of the relay loop ``x' = A x + Bu u``, ``sigma = C x`` from the start ``h0``
    (half period) in one call: (status, h, iterations, last relative step, z0, amplitude, power, first
    harmonic, half-period multipliers without the trivial one); status :data:`ORBIT`,
    :data:`NOT_CONVERGED` or :data:`NOT_VALID`."""
    n = A.shape[0]
    h, iters, rel = _newton(A, Bu, C, M, b, h0, maxiter)
    if not math.isfinite(h) or h <= 0:
        return (NOT_CONVERGED, h, iters, rel, np.zeros(n), math.nan, math.nan, math.nan,
                np.zeros(n - 1, dtype=np.complex128))
    status, z0, amp, power, first, half = _orbit_at(A, Bu, C, M, b, h, n_grid)
    return status, h, iters, rel, z0, amp, power, first, half


class _RelayLoop:
    """W in time scaled by w0 (t~ = w0 t), balanced: the realisation :func:`relay_orbits` scans."""

    def __init__(self, W: TransferFunction, M: float, b: float):
        mags = np.abs(np.concatenate([W.poles(), W.zeros()]))
        mags = mags[mags > 0]
        self.w0 = float(np.exp(np.mean(np.log(mags)))) if mags.size else 1.0
        self.span = (float(mags.min()) / self.w0, float(mags.max()) / self.w0) if mags.size else (1.0, 1.0)
        num = np.asarray(W.num) * self.w0 ** np.arange(len(W.num))[::-1]  # W(w0 s~)
        den = np.asarray(W.den) * self.w0 ** np.arange(len(W.den))[::-1]
        import scipy.linalg as sl  # here: scipy.signal costs ~1 s of import, and only this scan needs it
        import scipy.signal as ss

        A, B, C, _ = ss.tf2ss(num, den)
        A, T = sl.matrix_balance(A, permute=False)  # A = T^-1 A_orig T, so x_orig = T x
        self.A = np.ascontiguousarray(A, dtype=float)
        self.B = np.ascontiguousarray(np.linalg.solve(T, B).ravel(), dtype=float)
        self.C = np.ascontiguousarray((C @ T).ravel(), dtype=float)
        self.n, self.M, self.b = A.shape[0], float(M), float(b)

    def f(self, h: float) -> float:
        """f(h) = C z0(h) - b (NaN where I + Phi(h) is singular)."""
        f = float(_half_period(self.A, self.B, self.C, self.M, self.b, float(h))[1])
        return f if math.isfinite(f) else math.nan

    def residual(self, h: float, z0: np.ndarray) -> float:
        """|z(h) + z0| / |z0| of the orbit's state after the half period, from one exponential."""
        aug = np.zeros((self.n + 1, self.n + 1))
        aug[:self.n, :self.n] = self.A
        aug[:self.n, self.n] = -self.M * self.B
        zh = expm_pade6(aug * h) @ np.append(z0, 1.0)
        return float(np.linalg.norm(zh[:self.n] + z0) / max(np.linalg.norm(z0), 1e-300))


def relay_orbits(loop_or_W, M: float = 1.0, b: float = 0.0, *, n_dense: int = 400,
                 h_range: tuple[float, float] | None = None) -> HarmonicBalanceResult:
    r"""All exact symmetric unimodal orbits of ``W`` under :math:`u = -M\,\mathrm{sign}\,\sigma`
    (hysteresis ``b``), found by bracketing :math:`f(h)` on a log grid of half periods.

    Parameters
    ----------
    loop_or_W : a :class:`~chatter_gym.params.Loop` or a strictly proper transfer function.
    M, b : the relay's level (> 0) and hysteresis (>= 0).
    n_dense : grid points over the half period for the amplitude's search and the test that
        :math:`\sigma` does not switch before :math:`h` (>= 20).
    h_range : half periods scanned, in seconds; default :math:`\pi/\omega` for :math:`\omega` from
        :math:`10^{-3}` times the slowest to :math:`10^{3}` times the fastest corner frequency of ``W``.

    Returns
    -------
    HarmonicBalanceResult
        with method ``"exact"``; each :class:`~chatter_gym.hb.PeriodicSolution` has ``extra`` with
        ``multipliers`` (half period, without the trivial one), ``half_period`` (s),
        ``amplitude_first_harmonic`` and ``power_first_harmonic``.
    """
    W = loop_or_W.W if isinstance(loop_or_W, Loop) else TransferFunction.from_any(loop_or_W, "loop_or_W")
    M = check_positive("M", M)
    b = check_positive("b", b, allow_zero=True)
    nl = RelayWithHysteresis(M, b) if b > 0 else IdealRelay(M)
    if not W.strictly_proper:
        raise ValueError("loop_or_W must be strictly proper for the exact relay orbit (sigma would jump)")
    if int(n_dense) < 20:
        raise ValueError(f"n_dense must be >= 20, got {n_dense!r}")
    L = _RelayLoop(W, M, b)
    if h_range is None:
        hs = np.geomspace(math.pi * 1e-3 / L.span[1], math.pi * 1e3 / L.span[0], 361)
    else:
        lo, hi = (check_positive("h_range", v) for v in h_range)
        if not lo < hi:
            raise ValueError(f"h_range must be (lo, hi) with 0 < lo < hi, got {h_range!r}")
        hs = np.geomspace(lo * L.w0, hi * L.w0, 361)
    fs = np.array([L.f(h) for h in hs])
    sols = []
    for i in np.flatnonzero(np.isfinite(fs[:-1]) & np.isfinite(fs[1:]) & (fs[:-1] * fs[1:] <= 0)):
        try:
            h = brentq(L.f, hs[i], hs[i + 1], xtol=1e-300, rtol=1e-15, maxiter=200)
        except (ValueError, RuntimeError):
            continue
        if abs(L.f(h)) > 1e-8 * (abs(L.f(hs[i])) + abs(L.f(hs[i + 1]))):  # a pole of f, not a root
            continue
        status, z0, amp, power, _, lam = _orbit_at(L.A, L.B, L.C, L.M, L.b, float(h), int(n_dense))
        if status != ORBIT:
            continue
        rho = float(np.max(np.abs(lam))) if lam.size else 0.0
        w = math.pi / h * L.w0
        A1 = 4 * M * abs(complex(W(1j * w))) / math.pi
        extra = {"power_first_harmonic": A1 * A1 * w * w / 2, "amplitude_first_harmonic": A1,
                 "multipliers": [complex(x) for x in lam], "half_period": h / L.w0}
        sols.append(PeriodicSolution(amp, w, power * L.w0 ** 2, bool(rho < 1), rho, L.residual(h, z0), "exact",
                                     extra))
    reason = ""
    if not sols:
        reason = ("relative degree 1 with an ideal relay: ideal sliding mode, no finite-frequency orbit"
                  if W.relative_degree == 1 and b == 0 else
                  "no symmetric unimodal relay orbit with half-period in the scanned range")
    return HarmonicBalanceResult(W, nl, "exact", tuple(sols), reason)

r"""Exact symmetric periodic orbits of the relay loop (FOSMC, with or without hysteresis).

For a strictly proper :math:`W(s) = C(sI-A)^{-1}B` and :math:`u = -M\,\mathrm{sign}` with
hysteresis :math:`b \ge 0`, a symmetric orbit of half-period :math:`h` starts when :math:`\sigma`
rises through :math:`+b` (the control switches to :math:`-M`) and ends when it falls through
:math:`-b` at :math:`x(h) = -x(0)`. With :math:`\Phi(h) = e^{Ah}`, :math:`\Gamma(h) = \int_0^h e^{A\tau}d\tau\,B`,

.. math:: x_0(h) = M\,(I + \Phi(h))^{-1}\Gamma(h), \qquad f(h) = C x_0(h) - b = 0,

subject to :math:`\dot\sigma(0^-) > 0`, :math:`\sigma(t) > -b` on :math:`(0,h)`. Stability: the
half-period map :math:`x \mapsto -x(\tau(x))` has Jacobian :math:`-S\,\Phi(h)` with the saltation
matrix :math:`S = I + (f^+ - f^-)C/(Cf^-)`, :math:`f^\mp = -Ax_0 \mp MB`; it has the trivial
eigenvalue 1 along the flow; the orbit is stable iff all others lie inside the unit circle (those
of the full period are their squares). The time is scaled by the geometric mean :math:`w_0` of
the corner frequencies so that one code path is well conditioned over many decades of
:math:`\mu`. Amplitude is :math:`\sup|\sigma|` (dense grid + bounded maximisation), power the
exact time average of :math:`\dot\sigma^2` (Van Loan's integral of a quadratic form), and the
first harmonic of :math:`\sigma` is :math:`A_1 = 4M|W(j\omega)|/\pi` (a symmetric square wave
through :math:`W`).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg as sl
import scipy.signal as ss
from scipy.optimize import brentq, minimize_scalar

from ..params import Loop, TransferFunction, check_positive
from .describing_functions import IdealRelay, RelayWithHysteresis
from .results import HarmonicBalanceResult, PeriodicSolution

__all__ = ["relay_orbits"]


class _RelayLoop:
    def __init__(self, W: TransferFunction, M: float, b: float):
        mags = np.abs(np.concatenate([W.poles(), W.zeros()]))
        mags = mags[mags > 0]
        self.w0 = float(np.exp(np.mean(np.log(mags)))) if mags.size else 1.0
        self.span = (float(mags.min()) / self.w0, float(mags.max()) / self.w0) if mags.size else (1.0, 1.0)
        num = np.asarray(W.num) * self.w0 ** np.arange(len(W.num))[::-1]  # W(w0 s~), time t~ = w0 t
        den = np.asarray(W.den) * self.w0 ** np.arange(len(W.den))[::-1]
        A, B, C, _ = ss.tf2ss(num, den)
        A, T = sl.matrix_balance(A, permute=False)  # A = T^-1 A_orig T, so x_orig = T x
        self.A, self.B, self.C = A, np.linalg.solve(T, B).ravel(), (C @ T).ravel()
        self.n, self.M, self.b = A.shape[0], M, b
        self.Ab = np.zeros((self.n + 1, self.n + 1))  # affine flow z = [x; 1] with u = -M
        self.Ab[:self.n, :self.n] = self.A
        self.Ab[:self.n, self.n] = -M * self.B

    def x0(self, h: float) -> np.ndarray:
        E = sl.expm(self.Ab * h)
        Phi, G = E[:self.n, :self.n], -E[:self.n, self.n]  # G = M Gamma(h)
        return np.linalg.solve(np.eye(self.n) + Phi, G)

    def f(self, h: float) -> float:
        try:
            return float(self.C @ self.x0(h)) - self.b
        except np.linalg.LinAlgError:
            return math.nan

    def sigma(self, t, z0):
        return float(self.C @ (sl.expm(self.Ab * t) @ z0)[:self.n])

    def orbit(self, h: float, n_dense: int):
        x0 = self.x0(h)
        z0 = np.append(x0, 1.0)
        sig_dot0 = float(self.C @ (self.A @ x0 + self.M * self.B))  # just before the switch, u = +M
        if sig_dot0 <= 0:
            return None
        E = sl.expm(self.Ab * (h / n_dense))
        zs = np.empty((n_dense + 1, self.n + 1))
        zs[0] = z0
        for k in range(n_dense):
            zs[k + 1] = E @ zs[k]
        sig = zs[:, :self.n] @ self.C
        scale = max(np.max(np.abs(sig)), 1e-300)
        if np.any(sig[1:-1] + self.b < -1e-9 * scale):  # switched earlier than h: not this orbit
            return None
        resid = np.linalg.norm(zs[-1, :self.n] + x0) / max(np.linalg.norm(x0), 1e-300)
        k = int(np.argmax(np.abs(sig)))
        sg = 1.0 if sig[k] >= 0 else -1.0
        lo, hi = h * max(k - 1, 0) / n_dense, h * min(k + 1, n_dense) / n_dense
        r = minimize_scalar(lambda t: -sg * self.sigma(t, z0), bounds=(lo, hi), method="bounded",
                            options={"xatol": 1e-14 * h})
        amp = max(abs(sig[k]), -r.fun)
        # exact mean of sigma'^2 = (c z)^2 over the half period (Van Loan), c = [C A, -M C B]
        m = self.n + 1
        c = np.append(self.C @ self.A, -self.M * float(self.C @ self.B))
        VL = np.zeros((2 * m, 2 * m))
        VL[:m, :m], VL[:m, m:], VL[m:, m:] = -self.Ab.T, np.outer(c, c), self.Ab
        # in pieces of scaled length <= 1: over a long half period exp(-Ab^T h) and exp(Ab h) are far
        # apart in size and their product loses digits (5e-6 relative on H_multiple's w = 0.444 orbit)
        k = max(1, int(math.ceil(h)))
        F = sl.expm(VL * (h / k))
        G, E = F[m:, m:].T @ F[:m, m:], F[m:, m:]
        power, z = 0.0, z0
        for _ in range(k):
            power += float(z @ G @ z)
            z = E @ z
        power /= h
        # stability: half-period map -S Phi(h) with the saltation matrix at x(h) = -x0
        Phi = sl.expm(self.A * h)
        fm, fp = -self.A @ x0 - self.M * self.B, -self.A @ x0 + self.M * self.B
        S = np.eye(self.n) + np.outer(fp - fm, self.C) / float(self.C @ fm)
        lam = np.linalg.eigvals(-S @ Phi)
        lam = np.delete(lam, np.argmin(np.abs(lam - 1.0)))  # trivial multiplier along the flow
        rho = float(np.max(np.abs(lam))) if lam.size else 0.0
        return amp, power, rho, resid, lam


def relay_orbits(loop_or_W, M: float = 1.0, b: float = 0.0, *, n_dense: int = 400,
                 h_range: tuple[float, float] | None = None) -> HarmonicBalanceResult:
    r"""All exact symmetric unimodal orbits of ``W`` under :math:`u = -M\,\mathrm{sign}\,\sigma`
    (hysteresis ``b``), found by bracketing :math:`f(h)` on a log grid of half-periods.

    ``h_range`` (seconds) defaults to :math:`\pi/\omega` for :math:`\omega` from :math:`10^{-3}`
    times the slowest to :math:`10^{3}` times the fastest corner frequency of ``W``.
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
        out = L.orbit(h, int(n_dense))
        if out is None:
            continue
        amp, power, rho, resid, lam = out
        w = math.pi / h * L.w0
        A1 = 4 * M * abs(complex(W(1j * w))) / math.pi
        extra = {"power_first_harmonic": A1 * A1 * w * w / 2, "amplitude_first_harmonic": A1,
                 "multipliers": [complex(x) for x in lam], "half_period": h / L.w0}
        sols.append(PeriodicSolution(amp, w, power * L.w0 ** 2, bool(rho < 1), rho, float(resid), "exact", extra))
    reason = ""
    if not sols:
        reason = ("relative degree 1 with an ideal relay: ideal sliding mode, no finite-frequency orbit"
                  if W.relative_degree == 1 and b == 0 else
                  "no symmetric unimodal relay orbit with half-period in the scanned range")
    return HarmonicBalanceResult(W, nl, "exact", tuple(sols), reason)

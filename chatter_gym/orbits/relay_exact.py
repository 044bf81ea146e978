r"""The symmetric relay orbit in closed form (FOSMC, ideal or with hysteresis): no time stepping.

Between switches the relay loop is linear with a constant input, so over the half period
:math:`h` that starts where :math:`\sigma` rises through :math:`+b` (the control switches to
:math:`-M`) the state is :math:`z(t) = \Phi(t) z_0 - M\,\Gamma(t) B_u`, with
:math:`\Phi(t) = e^{At}` and :math:`\Gamma(t) = \int_0^t e^{A\tau}d\tau`. The symmetric orbit,
:math:`z(h) = -z_0`, gives

.. math:: z_0(h) = M\,(I + \Phi(h))^{-1}\Gamma(h) B_u, \qquad f(h) = C z_0(h) - b = 0,

(the algebra of :mod:`chatter_gym.hb.relay_orbit`, Tsypkin's locus in the time domain). Newton on
:math:`f` uses :math:`z_0'(h) = (I + \Phi)^{-1}(M \Phi B_u - A \Phi z_0)`. Amplitude
:math:`\sup|\sigma|` (a grid, then Newton on :math:`\dot\sigma = 0`), power :math:`\langle\dot\sigma^2\rangle`
(Van Loan's integral of a quadratic form), first harmonic :math:`4M|W(j\omega)|/\pi` and the
multipliers of the half-period map :math:`-S\,\Phi(h)` (saltation matrix :math:`S`) are closed
forms too. The matrix exponential is a Padé (6, 6) approximant with scaling and squaring
(:math:`\|A/2^s\|_1 \le 1/2`: truncation below :math:`10^{-16}`), in numba, so that one orbit is
a few dozen small exponentials in one call. The state is written in the coordinates of
:class:`~chatter_gym.orbits.flow.LoopFlow` (no reference loop), so :class:`OrbitResult` is the
same object :func:`~chatter_gym.orbits.orbit` returns (``orbit(..., method="exact")`` adds the
kernel's recording of one period as its ``trajectory``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..params import FirstOrderSMC, Loop
from ..sim.realization import realize
from .results import OrbitResult

__all__ = ["exact_relay_orbit", "expm_pade6", "is_relay"]

_PADE6 = np.array([1.0, 1.0 / 2, 5.0 / 44, 1.0 / 66, 1.0 / 792, 1.0 / 15840, 1.0 / 665280])


@njit(cache=True)
def expm_pade6(A):
    """e^A by the (6, 6) Padé approximant of A / 2^s, ||A / 2^s||_1 <= 1/2, squared s times."""
    n = A.shape[0]
    norm = 0.0
    for j in range(n):
        c = 0.0
        for i in range(n):
            c += abs(A[i, j])
        norm = max(norm, c)
    s = 0 if norm <= 0.5 else int(math.ceil(math.log2(norm / 0.5)))
    X = A / 2.0 ** s
    eye = np.eye(n)
    P = _PADE6[6] * eye
    Q = _PADE6[6] * eye
    for k in range(5, -1, -1):  # Horner: N(X) = sum c_k X^k, D(X) = sum (-1)^k c_k X^k
        P = X @ P + _PADE6[k] * eye
        Q = -(X @ Q) + _PADE6[k] * eye
    E = np.ascontiguousarray(np.linalg.solve(Q, P))
    for _ in range(s):
        E = E @ E
    return E


@njit(cache=True)
def _half_period(A, Bu, C, M, b, h):
    """(z0(h), f(h), f'(h), Phi(h)) of the symmetric orbit's condition (module docstring)."""
    n = A.shape[0]
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n] = A * h
    aug[:n, n] = Bu * h
    E = expm_pade6(aug)
    Phi = np.ascontiguousarray(E[:n, :n])
    G = np.ascontiguousarray(E[:n, n])  # Gamma(h) Bu
    K = np.eye(n) + Phi
    z0 = np.linalg.solve(K, M * G)
    dz0 = np.linalg.solve(K, M * (Phi @ Bu) - A @ (Phi @ z0))
    return z0, C @ z0 - b, C @ dz0, Phi


@njit(cache=True)
def _solve(A, Bu, C, M, b, h0, maxiter):
    """Newton on f(h) from h0 (steps limited to a factor 2): (h, iterations, last |dh| / h), h = NaN
    if it does not converge."""
    h, rel = h0, np.inf
    for it in range(1, maxiter + 1):
        _, f, df, _ = _half_period(A, Bu, C, M, b, h)
        if not (math.isfinite(f) and math.isfinite(df)) or df == 0.0:
            return math.nan, it, rel
        step = -f / df
        step = min(max(step, -0.5 * h), h)
        h += step
        rel = abs(step) / h
        if rel < 1e-15:
            return h, it, rel
    return (h if rel < 1e-12 else math.nan), maxiter, rel


@njit(cache=True)
def _amplitude(A, Bu, C, M, z0, h, n_grid):
    """sup |sigma| over the half period (the other half is its mirror): the grid's largest point,
    then Newton on sigma' = C(A z - M Bu) = 0 from it; and the grid's least sigma + b (validity)."""
    n = A.shape[0]
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n] = A
    aug[:n, n] = -M * Bu
    step = expm_pade6(aug * (h / n_grid))
    z = np.append(z0, 1.0)
    best, t_best, least = abs(C @ z0), 0.0, np.inf
    for k in range(1, n_grid):
        z = step @ z
        s = C @ z[:n]
        least = min(least, s)
        if abs(s) > best:
            best, t_best = abs(s), k * h / n_grid
    t = t_best
    for _ in range(30):  # Newton on sigma'(t) = 0 near the grid's maximum
        zt = expm_pade6(aug * t) @ np.append(z0, 1.0)
        x = zt[:n]
        d1 = C @ (A @ x - M * Bu)
        d2 = C @ (A @ (A @ x - M * Bu))
        if d2 == 0.0:
            break
        dt = -d1 / d2
        if abs(dt) > h / n_grid:
            break
        t += dt
        if abs(dt) < 1e-15 * h:
            break
    if 0.0 <= t <= h:
        best = max(best, abs(C @ (expm_pade6(aug * t) @ np.append(z0, 1.0))[:n]))
    return best, least


@njit(cache=True)
def _power(A, Bu, C, M, z0, h):
    """<sigma'^2> over the half period: Van Loan's block exponential, in pieces of length <= 1/||A||."""
    n = A.shape[0]
    m = n + 1
    Ab = np.zeros((m, m))
    Ab[:n, :n] = A
    Ab[:n, n] = -M * Bu
    c = np.zeros(m)
    c[:n] = C @ A
    c[n] = -M * (C @ Bu)
    norm = np.max(np.sum(np.abs(A), axis=0))
    k = max(1, int(math.ceil(h * norm)))
    VL = np.zeros((2 * m, 2 * m))
    VL[:m, :m] = -Ab.T * (h / k)
    VL[:m, m:] = np.outer(c, c) * (h / k)
    VL[m:, m:] = Ab * (h / k)
    F = expm_pade6(VL)
    E = np.ascontiguousarray(F[m:, m:])
    G = E.T @ np.ascontiguousarray(F[:m, m:])
    z = np.append(z0, 1.0)
    total = 0.0
    for _ in range(k):
        total += z @ (G @ z)
        z = E @ z
    return total / h


def is_relay(controller) -> bool:
    """Whether the closed form applies: FOSMC, ideal or with hysteresis, without boundary layer."""
    return isinstance(controller, FirstOrderSMC) and controller.boundary_layer == 0


def exact_relay_orbit(loop: Loop, controller: FirstOrderSMC, frequency: float, *, n_grid: int = 64,
                      maxiter: int = 50) -> OrbitResult:
    r"""The symmetric orbit of the relay loop in closed form, by Newton on the half period from
    :math:`h_0 = \pi/\omega` (``frequency``: e.g. harmonic balance's). Raises ``ValueError`` for a
    boundary layer (not a relay) and when Newton fails or lands on no valid orbit (a switch before
    :math:`h`, or :math:`\sigma` not rising at the section)."""
    if not is_relay(controller):
        raise ValueError("controller must be a FirstOrderSMC without boundary layer (a relay)")
    if not (isinstance(frequency, (int, float)) and math.isfinite(frequency) and frequency > 0):
        raise ValueError(f"frequency must be a finite number > 0, got {frequency!r}")
    r = realize(loop)
    A, Bu, C = (np.ascontiguousarray(v, dtype=float) for v in (r.A, r.Bu, r.C))
    M, b = float(controller.M), float(controller.hysteresis)
    h, iters, rel = _solve(A, Bu, C, M, b, math.pi / frequency, int(maxiter))
    if not math.isfinite(h) or h <= 0:
        raise ValueError(f"no relay orbit found from frequency {frequency!r} (Newton did not converge)")
    z0, _, _, Phi = _half_period(A, Bu, C, M, b, h)
    amp, least = _amplitude(A, Bu, C, M, z0, h, int(n_grid))
    rising = float(C @ (A @ z0 + M * Bu))  # just before the switch, u = +M
    if rising <= 0 or least < -b - 1e-9 * amp:
        raise ValueError(f"Newton from frequency {frequency!r} found no valid symmetric relay orbit")
    power = _power(A, Bu, C, M, z0, h)
    w = math.pi / h
    first = 4 * M * abs(complex(C @ np.linalg.solve(1j * w * np.eye(A.shape[0]) - A, Bu))) / math.pi
    fm, fp = A @ z0 + M * Bu, A @ z0 - M * Bu  # the field before and after the switch at z0
    S = np.eye(A.shape[0]) + np.outer(fp - fm, C) / float(C @ fm)
    half = np.linalg.eigvals(-(S @ Phi))  # the half-period map's Jacobian at -z0 = z(h), mirrored
    half = np.delete(half, np.argmin(np.abs(half - 1.0)))  # the trivial one, along the flow
    half = half[np.argsort(-np.abs(half))]
    T = 2 * h
    err = {q: float(rel) for q in ("period", "amplitude", "power", "first_harmonic")}
    return OrbitResult(loop=loop, controller=controller, period=T, amplitude=float(amp), power=float(power),
                       first_harmonic=float(first), multipliers=tuple(complex(x) for x in half * half),
                       half_period_multipliers=tuple(complex(x) for x in half), symmetric=True,
                       state=tuple(float(x) for x in z0), mode=1, section_state=tuple(float(x) for x in z0),
                       section_time=0.0, steps=0, error=err, newton_iterations=int(iters), measured_period=T)

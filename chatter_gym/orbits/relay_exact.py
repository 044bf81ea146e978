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
from .dense import dot, expm_apply, expm_pade6, matmul, matvec, norm1, solve
from .flow import PeriodRecording
from .relay_start import balance_roots
from .results import OrbitResult

__all__ = ["exact_relay_orbit", "expm_pade6", "is_relay", "stable_relay_orbit"]

#: steps of the kernel's recording of one period (``OrbitResult.trajectory``)
_RECORD_STEPS = 128
#: Newton's iterations on the half period, and the grid of the amplitude's search over it
MAXITER, N_GRID = 50, 64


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
def _solve(A, Bu, C, M, b, h0, maxiter):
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
    for sigma' = c [x; 1] scaled to |c| = 1 (and the integral by |c|^2 after): unscaled, a fast
    actuator's c (|c| = 512 on a random loop, mu^2 = 1.3e-5) made the block's c c^T part 326 in norm,
    ten squarings of a badly scaled matrix put the power 4.7e-11 off an adaptive quadrature of the
    same integrand, scaled 3.6e-14 (docs/orbits.md, "Error estimates on random loops")."""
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
def _relay_core(A, Bu, C, M, b, h0, maxiter, n_grid):
    """The whole orbit from the start h0 in one call: (status, h, iterations, last relative step, z0,
    amplitude, power, first harmonic, half-period multipliers without the trivial one); status 0: an
    orbit, 1: Newton did not converge, 2: it converged to no valid orbit."""
    n = A.shape[0]
    z0 = np.zeros(n)
    none = np.zeros(n - 1, dtype=np.complex128)
    h, iters, rel = _solve(A, Bu, C, M, b, h0, maxiter)
    if not math.isfinite(h) or h <= 0:
        return 1, h, iters, rel, z0, math.nan, math.nan, math.nan, none
    z0, _, _, Phi = _half_period(A, Bu, C, M, b, h)
    amp, least = _amplitude(A, Bu, C, M, z0, h, n_grid)
    Az = matvec(A, z0)
    fm, fp = Az + M * Bu, Az - M * Bu  # the field just before the switch at z0 (u = +M) and just after
    if not dot(C, fm) > 0 or least < -b - 1e-9 * amp:  # sigma not rising at the section, or an earlier switch
        return 2, h, iters, rel, z0, amp, math.nan, math.nan, none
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
    return 0, h, iters, rel, z0, amp, power, first, half


def is_relay(controller) -> bool:
    """Whether the closed form applies: FOSMC, ideal or with hysteresis, without boundary layer."""
    return isinstance(controller, FirstOrderSMC) and controller.boundary_layer == 0


def exact_relay_orbit(loop: Loop, controller: FirstOrderSMC, frequency: float, *, n_grid: int = N_GRID,
                      maxiter: int = MAXITER) -> OrbitResult:
    r"""The symmetric orbit of the relay loop in closed form, by Newton on the half period from
    :math:`h_0 = \pi/\omega` (``frequency``: e.g. harmonic balance's). Raises ``ValueError`` for a
    boundary layer (not a relay) and when Newton fails or lands on no valid orbit (a switch before
    :math:`h`, or :math:`\sigma` not rising at the section)."""
    if not is_relay(controller):
        raise ValueError("controller must be a FirstOrderSMC without boundary layer (a relay)")
    if not (isinstance(frequency, (int, float)) and math.isfinite(frequency) and frequency > 0):
        raise ValueError(f"frequency must be a finite number > 0, got {frequency!r}")
    out = _RelayProblem(loop, controller).orbit(frequency, int(n_grid), int(maxiter))
    if isinstance(out, str):
        raise ValueError(f"{out} from frequency {frequency!r}")
    return out


@njit(cache=True, error_model="numpy")
def _stable_from_balance(num, den, A, Bu, C, M, b, maxiter, n_grid):
    """:func:`stable_relay_orbit` in one call: the balance frequencies, the orbit from each, and the
    stable one of largest amplitude (status 3 when there is none)."""
    best = (3, math.nan, 0, math.nan, np.zeros(A.shape[0]), -1.0, math.nan, math.nan,
            np.zeros(A.shape[0] - 1, dtype=np.complex128))
    for w in balance_roots(num, den, math.pi * b / (4.0 * M)):
        out = _relay_core(A, Bu, C, M, b, math.pi / w, maxiter, n_grid)
        if out[0] == 0 and out[5] > best[5] and (out[8].size == 0 or np.max(np.abs(out[8])) < 1.0):
            best = out
    return best


def stable_relay_orbit(loop: Loop, controller: FirstOrderSMC) -> OrbitResult | None:
    """The stable symmetric orbit of largest amplitude among those Newton reaches from the relay's
    describing-function frequencies (:func:`.relay_start.balance_frequencies`, in numba), or None."""
    problem = _RelayProblem(loop, controller)
    W = loop.W
    out = _stable_from_balance(np.asarray(W.num, dtype=float), np.asarray(W.den, dtype=float), problem.A,
                               problem.Bu, problem.C, problem.M, problem.b, MAXITER, N_GRID)
    return None if out[0] == 3 else problem.result(out)


class _RelayProblem:
    """One relay loop realised once (the realisation costs more than an orbit), its orbits from
    start frequencies."""

    def __init__(self, loop: Loop, controller: FirstOrderSMC):
        self.loop, self.controller = loop, controller
        r = realize(loop)
        self.A, self.Bu, self.C = (np.ascontiguousarray(v, dtype=float) for v in (r.A, r.Bu, r.C))
        self.M, self.b = float(controller.M), float(controller.hysteresis)

    def orbit(self, frequency: float, n_grid: int = N_GRID, maxiter: int = MAXITER):
        """The orbit Newton reaches from ``frequency``, or why there is none (a string)."""
        out = _relay_core(self.A, self.Bu, self.C, self.M, self.b, math.pi / frequency, maxiter, n_grid)
        if out[0] == 1:
            return "no relay orbit found (Newton did not converge)"
        if out[0] == 2:
            return "Newton found no valid symmetric relay orbit"
        return self.result(out)

    def result(self, core) -> OrbitResult:
        """The OrbitResult of a valid orbit from :func:`_relay_core`'s output."""
        _, h, iters, rel, z0, amp, power, first, half = core
        half = half[np.argsort(-np.abs(half))]
        T = 2 * h
        err = dict.fromkeys(("period", "amplitude", "power", "first_harmonic"), float(rel))
        state = tuple(z0.tolist())
        return OrbitResult(loop=self.loop, controller=self.controller, period=T, amplitude=amp, power=power,
                           first_harmonic=first, multipliers=tuple((half * half).tolist()),
                           half_period_multipliers=tuple(half.tolist()), symmetric=True, state=state, mode=1,
                           section_state=state, section_time=0.0, steps=0, error=err, newton_iterations=iters,
                           measured_period=T,
                           # the trajectory (plots) is the kernel's, recorded when first read, as for a shot orbit
                           recording=PeriodRecording((self.loop, self.controller), z0, 1, T, _RECORD_STEPS))

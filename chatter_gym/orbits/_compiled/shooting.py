r"""Shooting in one numba call: the symmetric orbit's Newton, levels and metrics over the kernel's own
single-loop runner, for any controller the kernel runs, without Python in the loop (for |sigma|^(1/2)
the levels are phase-locked instead, :mod:`.phase_lock`, on this module's runs).

:mod:`chatter_gym.orbits._shooting` and :mod:`chatter_gym.orbits._levels` solve the same problem in
Python, one kernel call per Newton step; on a strongly attracting loop (paper 000's Table II) those
calls cost more than the long simulation they replace. Here every run is a call of the kernel's
``_run_one`` from numba, on the loop's own packed rows, so the physics is still the kernel's alone.
The unknowns are those of the Python shooting (:math:`z = (x, v)` in the loop's balanced
coordinates, and :math:`T`), the residual the half-period one, :math:`G = \varphi_{T/2}(z) + z`, and
each Newton step orthogonal to the flow. What differs, to spend fewer steps:

* the first Newton runs at half the first level's steps (its discretisation error is far below
  the guess's), from one forward-difference Jacobian, with Broyden updates after it; a fresh one at
  its orbit starts every level's Newton (chord and Broyden steps, on a copy);
* Newton stops at the first point whose step is below the tolerance, without taking it;
* the metrics run starts from the orbit's mirror point :math:`(-z, -s)`, a quarter period before an
  up marker, so that the three markers the first harmonic needs fall in 2.5 periods, not 3;
* the multipliers (:func:`fd_jacobian`, at the finest level) and the grid-phase probe
  (:func:`phase_probe`) are calls of their own, made by :mod:`.orbit` where needed.

This module holds, in this order:

* the runs on the kernel (its one importer outside ``sim``), the residuals, the Newton steps and the
  section runs;
* the Newton: forward-difference Jacobians and Broyden's quasi-Newton, one implementation for the
  unlocked levels (shooting's residual, the step orthogonal to the flow) and the phase-locked ones
  (:mod:`.phase_lock`: the square system with the phase condition), chosen by ``kind`` (a residual
  passed in as a function would do the same, but a numba function that takes one cannot be cached);
* the unlocked levels: the symmetric orbit at N, 2N, ... steps per half period solved from (nearly)
  the same point, its forward-difference Jacobian and the grid-phase probe; what
  ``orbit(method="compiled")`` runs for the relay and for rho other than 1/2 (:mod:`.orbit`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ...hb.dense import solve
from ...sim._kernel.driver import _run_one, scalar_path
from ...sim._kernel.layout import (K_TMARK, K_TPREV, M_DIVERGED, M_NEV, M_NUP, M_TLAST, N_METRICS, NEWTON_RTOL,  # noqa: F401
                                   NO_MARK, FALSE, ONE, TRUE, ZERO)

#: status codes of the compiled shootings
OK, FAILED_NEWTON, DIVERGED, WRONG_MODE, FEW_MARKERS = 0, 1, 2, 3, 4
#: the locked levels' own: the orbit switches more than twice a period (:mod:`.phase_lock` holds one switch)
SWITCHES = 5
#: what each failing status means, for the error of the caller
STATUS_MESSAGES = {FAILED_NEWTON: "Newton did not converge", DIVERGED: "the loop diverged during shooting",
                   WRONG_MODE: "Newton converged on a point whose end mode is not the orbit's",
                   FEW_MARKERS: "the run met too few up markers (no oscillation)",
                   SWITCHES: "the orbit switches more than twice a period (the lock holds one switch in place)"}
#: forward-difference step, relative to each unknown's scale: the kernel's flow map is smooth to
#: ~1e-12 (event times to 1e-13), so the step error ~eps and the round-off ~1e-12/eps balance here
FD_STEP = 1e-6
#: Newton's relative step at or below which it stops where the steps no longer shrink (the kernel's
#: noise floor, as shooting.NOISE_FLOOR)
NOISE_FLOOR = 1e-9
#: the metrics run, in periods from the mirror point: markers at ~1/4, 5/4, 9/4
METRIC_PERIODS = 2.5
#: The first run resolves the loop's fastest time constant with at least this many steps.
STEPS_PER_TIME_CONSTANT = 2


@njit(cache=True, error_model="numpy")
def _run(X, modes, marks, loop, h, N, tmeas, bound, rec, met, n, harmonic, generic):
    """The kernel's ``_run_one`` from t = 0 as a call: the compiled orbits' one entry into the kernel,
    compiled once for all of them. Numba inlines ``_run_one`` into its callers and generates each
    compiled function's machine code with all it links in, so the small functions between the levels
    and this (:func:`advance`, the residuals, the metrics runs) are inlined into theirs: as calls,
    each would generate the kernel's code once more (docs/simulation.md, "Compilation"). ``generic`` is an argument here, so
    numba prunes the generic paths of a 3-state loop away (out of the work tuple it could not)."""
    # ZERO, TRUE: the kernel's own overload of _run_one (not one for literals); generic: None for a
    # 3-state loop, which compiles the kernel's scalar path alone (as a batch of 3-state loops does)
    _run_one(X, modes, marks, loop, 0.0, h, N, tmeas, bound, rec, ZERO, met, n, harmonic, NEWTON_RTOL, TRUE, generic)


@njit(cache=True, error_model="numpy", inline="always")
def advance(loop, bound, n, z, mode, dur, N, measure, harmonic, work, period=0.0):
    """One run of N steps of dur / N from (z, mode) at t = 0, in place in the work arrays
    (:func:`work_arrays`; X: the end state [x, v]; ``count[0]``: steps so far; ``period`` > 0: the
    first harmonic's period until a second up marker measures it); returns whether it did not diverge."""
    X, modes, marks, met, rec, count, generic = work
    d = z.shape[0]
    for q in range(n + 1):
        X[q] = z[q] if q < d else 0.0
    count[0] += N
    modes[0] = mode
    marks[K_TMARK], marks[K_TPREV] = NO_MARK, period
    _run(X, modes, marks, loop, dur / N, N, 0.0 if measure else np.inf, bound, rec, met, n, harmonic, generic)
    return met[M_DIVERGED] == 0.0


@njit(cache=True, error_model="numpy")
def resolved(A, T, steps, max_steps):
    """``steps`` doubled (up to ``max_steps``) until a step of T / (2 steps) resolves the fastest time
    constant of the loop (state matrix A) with :data:`STEPS_PER_TIME_CONSTANT` steps: a coarser first
    run of RK4 can diverge (a fast actuator at 16 steps per half period). The row-sum norm, which bounds
    every |eig A|, is tried first."""
    norm = 0.0
    for i in range(A.shape[0]):
        norm = max(norm, np.sum(np.abs(A[i])))
    if 0.5 * T / steps * STEPS_PER_TIME_CONSTANT * norm <= 1.0:
        return steps
    rate = np.max(np.abs(np.linalg.eigvals(A.astype(np.complex128))))
    while 2 * steps <= max_steps and 0.5 * T / steps * STEPS_PER_TIME_CONSTANT * rate > 1.0:
        steps *= 2
    return steps


@njit(cache=True, error_model="numpy")
def work_arrays(n, generic):
    """The work of :func:`advance`: the arrays X, modes, marks, met, rec, count and the kernel's paths
    (``generic``, :func:`kernel_paths`: None or TRUE; numba compiles a caller once for each)."""
    return (np.zeros(n + 1), np.zeros(1, dtype=np.int64), np.zeros(2), np.zeros(N_METRICS), np.zeros((1, 4)),
            np.zeros(1, dtype=np.int64), generic)


def kernel_paths(n: int):
    """The ``generic`` argument of the numba entry points for a loop of state dimension n: None where the
    kernel runs its scalar 3-state path (numba then compiles that path alone, not the generic one too:
    ~10 s of a first compile), else TRUE."""
    return None if scalar_path(n) else TRUE


@njit(cache=True, error_model="numpy")
def scales(y, n, has_v, k2):
    """Size of each unknown (shooting._scales): the linear state's sup norm, v's triangle-wave
    amplitude k2 T/4, and T."""
    d = y.shape[0] - 1
    xs = 1e-300
    for q in range(n):
        xs = max(xs, abs(y[q]))
    sc = np.full(d + 1, xs)
    if has_v:
        sc[n] = max(abs(y[n]), k2 * y[d] / 4.0, 1e-300)
    sc[d] = y[d]
    return sc



@njit(cache=True, error_model="numpy", inline="always")
def _residual(loop, bound, n, y, mode, N, G, work):
    """G(y) = phi_{T/2}(z) + z into G; returns (finite, end mode is -mode)."""
    X, modes, marks, met, rec, count, _ = work
    d = G.shape[0]
    if not advance(loop, bound, n, y[:d], mode, 0.5 * y[d], N, FALSE, FALSE, work, 0.0):
        return False, False
    for q in range(d):
        G[q] = (X[q] if q < n else X[n]) + y[q]
    return True, modes[0] == -mode


@njit(cache=True, error_model="numpy")
def _newton_step(J, G, y, sc):
    """The step solving the linearised G = 0 orthogonally to the flow (shooting._newton_step), in
    scaled unknowns, damped so that T never shrinks below a fifth."""
    d = G.shape[0]
    f = J[:, d] / math.sqrt(np.sum(J[:, d] ** 2))
    aug = np.zeros((d + 1, d + 1))
    rhs = np.zeros((d + 1, 1))
    for i in range(d):
        for j in range(d + 1):
            aug[i, j] = J[i, j] * sc[j]
        aug[d, i] = f[i] * sc[i]
        rhs[i, 0] = -G[i]
    delta = solve(aug, rhs)[:, 0] * sc
    lam = 1.0
    while y[d] + lam * delta[d] <= 0.2 * y[d]:
        lam *= 0.5
    return lam * delta


@njit(cache=True, error_model="numpy", inline="always")
def locked_residual(loop, bound, n, y, lock, N, F, work):
    """The phase-locked residual (:mod:`.phase_lock`): F(y) = (phi_{T/2}(-z) - z, tau - lock T / (2N)) into F;
    returns (finite, end mode +1 after a marker)."""
    X, modes, marks, met, rec, count, _ = work
    d = y.shape[0] - 1
    T = y[d]
    if not advance(loop, bound, n, -y[:d], -ONE, 0.5 * T, N, FALSE, FALSE, work, 0.0):
        return False, False
    for q in range(d):
        F[q] = (X[q] if q < n else X[n]) - y[q]
    tau = marks[K_TMARK]  # the run's last up marker (NO_MARK, -1e300, if none)
    seen = tau >= 0.0
    F[d] = (tau if seen else 0.0) - lock * 0.5 * T / N
    return True, seen and modes[0] == 1



@njit(cache=True, error_model="numpy")
def locked_step(J, F, y, sc):
    """The Newton step of the phase-locked square system, rows and columns scaled by the unknowns' sizes, damped
    so that T never shrinks below a fifth."""
    m = y.shape[0]
    K = np.empty((m, m))
    rhs = np.empty((m, 1))
    for i in range(m):
        for j in range(m):
            K[i, j] = J[i, j] * sc[j] / sc[i]
        rhs[i, 0] = -F[i] / sc[i]
    delta = solve(K, rhs)[:, 0] * sc
    lam = 1.0
    while y[m - 1] + lam * delta[m - 1] <= 0.2 * y[m - 1]:
        lam *= 0.5
    return lam * delta



@njit(cache=True, error_model="numpy", inline="always")
def _metrics(loop, bound, n, y, mode, N, met_out, work):
    """The kernel's metrics over METRIC_PERIODS periods from the mirror point (-z, -mode) at N steps per
    half period, into met_out; returns (status, time of the first up marker after the mirror point)."""
    X, modes, marks, met, rec, count, _ = work
    d = y.shape[0] - 1
    T = y[d]
    if not advance(loop, bound, n, -y[:d], -mode, METRIC_PERIODS * T, int(2 * METRIC_PERIODS * N), TRUE, TRUE,
                    work, 0.0):
        return DIVERGED, math.nan
    met_out[:] = met
    if met[M_NUP] < 3:
        return FEW_MARKERS, math.nan
    # the up markers are T apart on the periodic run: the first is the last one less (count - 1) periods
    return OK, met[M_TLAST] - (met[M_NUP] - 1) * T


@njit(cache=True, error_model="numpy", inline="always")
def section_runs(loop, bound, n, y, mode, N, tau, generic):
    """The states 1, 2 and 3 thousandths of a step before the up marker ``tau`` after the mirror point
    (-z, -mode), at N steps per half period (the three runs of ``orbit._section_runs``: one run to the
    earliest, then one step to each of the others; ``generic``: :func:`kernel_paths`). Returns (times (3,),
    states (3, d), kernel steps)."""
    d = y.shape[0] - 1
    T = y[d]
    work = work_arrays(n, generic)
    X, modes, marks, met, rec, count, _ = work
    delta = 1e-3 * T / (2 * N)
    times = tau - delta * np.arange(1.0, 4.0)
    states = np.full((3, d), np.nan)
    z = -y[:d]
    m = -mode
    for k in (2, 1, 0):
        dur = times[2] if k == 2 else delta
        steps = max(16, int(round(2 * N * times[2] / T))) if k == 2 else 1
        if not advance(loop, bound, n, z, m, dur, steps, FALSE, FALSE, work, 0.0):
            return times, states, work[5][0]
        for q in range(d):
            states[k, q] = X[q] if q < n else X[n]
        z, m = states[k].copy(), modes[0]
    return times, states, work[5][0]


#: the residual and step of :func:`fd_columns` and :func:`quasi_newton`: shooting's (the step orthogonal to
#: the flow; ``arg`` the start's mode) or the phase-locked square system's (``arg`` the lock)
UNLOCKED, LOCKED = 0, 1


@njit(cache=True, error_model="numpy", inline="always")
def _resid(kind, loop, bound, n, y, arg, N, G, work):
    if kind == LOCKED:
        return locked_residual(loop, bound, n, y, arg, N, G, work)
    return _residual(loop, bound, n, y, int(arg), N, G, work)


@njit(cache=True, error_model="numpy", inline="always")
def _stepper(kind, J, G, y, sc):
    return locked_step(J, G, y, sc) if kind == LOCKED else _newton_step(J, G, y, sc)



@njit(cache=True, error_model="numpy")
def fd_columns(kind, loop, bound, n, y, arg, N, G, sc, work):
    """Forward differences of the residual's G at y (G given): a len(G) x len(y) matrix, or a NaN one if a run fails."""
    rows, cols = G.shape[0], y.shape[0]
    J = np.empty((rows, cols))
    Gp = np.empty(rows)
    for j in range(cols):
        yp = y.copy()
        hj = FD_STEP * sc[j]
        yp[j] += hj
        fin, _ = _resid(kind, loop, bound, n, yp, arg, N, Gp, work)
        if not fin:
            J[:, :] = np.nan
            return J
        for i in range(rows):
            J[i, j] = (Gp[i] - G[i]) / hj
    return J


@njit(cache=True, error_model="numpy")
def quasi_newton(kind, loop, bound, n, has_v, k2, y, arg, N, J, G, evaluate, ok, tol, maxiter, work, update):
    """Quasi-Newton at N steps per half period from y with the Jacobian J (updated by Broyden's
    formula if ``update``, evaluated afresh where a step does not halve the residual); y, J and G in
    place. ``evaluate``: G is evaluated at y first; else G is given and ``ok`` says whether it ends in
    the right mode. (The flags are layout's TRUE/FALSE or bool variables, never literals, so that numba
    compiles one overload per ``kind``: docs/simulation.md, "Compilation".)

    It stops at the first point whose Newton step is below ``tol`` relative (or below the noise
    floor and no longer shrinking), without taking that step or evaluating a residual after it: y
    is then within the tolerance of the level's orbit, and G is the residual at y. Returns
    (status, iterations)."""
    rows, cols = J.shape[0], y.shape[0]
    Gn = np.empty(rows)
    if evaluate:
        fin, ok = _resid(kind, loop, bound, n, y, arg, N, G, work)
        if not fin:
            return DIVERGED, 0
    last, wrong = math.inf, 0
    for it in range(1, maxiter + 1):
        sc = scales(y, n, has_v, k2)
        step = _stepper(kind, J, G, y, sc)
        size = 0.0
        for j in range(cols):
            size = max(size, abs(step[j]) / sc[j])
        if not math.isfinite(size):
            return FAILED_NEWTON, it
        if size <= tol or (size <= NOISE_FLOOR and size > 0.5 * last):
            if ok:
                return OK, it
            # a converged point whose end mode is wrong (no switch where the orbit has one): twice
            # in a row, so that a point on a mode's edge is not failed (shooting.WRONG_MODE_FAILS)
            wrong += 1
            if wrong == 2:
                return WRONG_MODE, it
        else:
            wrong = 0
        yn = y + step
        fin, ok = _resid(kind, loop, bound, n, yn, arg, N, Gn, work)
        if not fin:
            return DIVERGED, it
        if np.sum((Gn / sc[:rows]) ** 2) > 0.25 * np.sum((G / sc[:rows]) ** 2):
            J[:, :] = fd_columns(kind, loop, bound, n, yn, arg, N, Gn, scales(yn, n, has_v, k2), work)
            if not np.all(np.isfinite(J)):
                return DIVERGED, it
        elif update:  # Broyden's update in the scaled unknowns
            u = step / sc
            J += np.outer(Gn - G - J @ step, u / sc) / np.sum(u * u)
        y[:] = yn
        G[:] = Gn
        last = size
    return FAILED_NEWTON, maxiter


@njit(cache=True, error_model="numpy")
def core_levels(loop, bound, n, has_v, k2, y, mode, N, levels, J, tol, pre_tol, maxiter, pre, generic):
    """Newton and metrics at ``levels`` levels of N, 2N, ... steps per half period from y, in place.

    ``pre``: first a Newton to ``pre_tol`` at N/2 from a forward-difference Jacobian at y (a first
    guess), then a fresh one J at its orbit, from which every level's Newton starts (chord and
    Broyden steps, on a copy); else J is that one (from a call before). ``generic``: :func:`kernel_paths`
    (as in every numba entry point of the compiled shooting). Returns (status, levels
    done, iterations, met (levels, N_METRICS), the first up marker after each level's mirror point
    (levels,), J, kernel steps run)."""
    d = y.shape[0] - 1
    work = work_arrays(n, generic)
    mets = np.full((levels, N_METRICS), np.nan)
    marks = np.full(levels, np.nan)
    iters = 0
    G = np.empty(d)
    if pre:
        h = N // 2
        fin, ok = _residual(loop, bound, n, y, mode, h, G, work)
        if not fin:
            return DIVERGED, 0, iters, mets, marks, J, work[5][0]
        J = fd_columns(UNLOCKED, loop, bound, n, y, mode, h, G, scales(y, n, has_v, k2), work)
        status, it = quasi_newton(UNLOCKED, loop, bound, n, has_v, k2, y, mode, h, J, G, FALSE, ok, pre_tol,
                                  maxiter, work, TRUE)
        iters += it
        if status != OK:
            return status, 0, iters, mets, marks, J, work[5][0]
        J = fd_columns(UNLOCKED, loop, bound, n, y, mode, h, G, scales(y, n, has_v, k2), work)
    chord = J.copy()  # Newton updates its Jacobian in place; J stays the difference quotient
    for lev in range(levels):
        M = N << lev
        status, it = quasi_newton(UNLOCKED, loop, bound, n, has_v, k2, y, mode, M, chord, G, TRUE, FALSE, tol,
                                  maxiter, work, TRUE)
        iters += it
        if status != OK:
            return status, lev, iters, mets, marks, J, work[5][0]
        status, marks[lev] = _metrics(loop, bound, n, y, mode, M, mets[lev], work)
        if status != OK:
            return status, lev, iters, mets, marks, J, work[5][0]
    return OK, levels, iters, mets, marks, J, work[5][0]



@njit(cache=True, error_model="numpy")
def fd_jacobian(loop, bound, n, has_v, k2, y, mode, N, generic):
    """The forward-difference Jacobian of the half-period residual at y, N steps per half period,
    and the kernel steps run (NaN entries if a run diverged)."""
    work = work_arrays(n, generic)
    G = np.empty(y.shape[0] - 1)
    _residual(loop, bound, n, y, mode, N, G, work)
    return fd_columns(UNLOCKED, loop, bound, n, y, mode, N, G, scales(y, n, has_v, k2), work), work[5][0]



@njit(cache=True, error_model="numpy")
def phase_probe(loop, bound, n, has_v, k2, y, mode, N, J, tol, maxiter, generic):
    """The orbit solved again at N steps per half period with the step grid shifted by half a step
    along it (from the point half a step after y, J as chord), and its metrics: the grid-phase part of
    the error (``levels.phase_spread``). Returns (status, met, kernel steps)."""
    work = work_arrays(n, generic)
    X, modes, marks, met, rec, count, _ = work
    d = y.shape[0] - 1
    ys = y.copy()
    met_out = np.full(N_METRICS, np.nan)
    if not advance(loop, bound, n, y[:d], mode, 0.25 * y[d] / N, ONE, FALSE, FALSE, work, 0.0):
        return DIVERGED, met_out, count[0]
    for q in range(d):
        ys[q] = X[q] if q < n else X[n]
    G = np.empty(d)
    status, _ = quasi_newton(UNLOCKED, loop, bound, n, has_v, k2, ys, mode, N, J.copy(), G, TRUE, FALSE, tol,
                             maxiter, work, TRUE)
    if status == OK:
        status, _ = _metrics(loop, bound, n, ys, mode, N, met_out, work)
    return status, met_out, count[0]

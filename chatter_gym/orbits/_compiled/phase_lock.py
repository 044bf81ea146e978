r"""Phase-locked shooting in numba: the symmetric orbit at levels whose step grid meets the switch at
the same place in its step, so that the levels' error is a clean power series in the step.

The kernel's super-twisting steps lose order next to a switch: :math:`|\sigma|^{1/2}` makes the
vector field :math:`\sim |t - t_e|^{1/2}` there, and the RK4 steps within a few steps of the switch
leave errors of :math:`h^{3/2}` and :math:`h^{5/2}` whose constants depend on the switch's place
in its step (docs/orbits.md, "The grid phase"). Held at one place at every level, the constants are
the same and the error is

.. math:: Q_h - Q = a\,h^{3/2} + b\,h^{5/2} + O(h^3)

(after eliminating the two terms the differences shrink at order ~4: studies/orbits/README.md), so
that Richardson's extrapolation (:mod:`.extrapolation`) removes them. The lock is a condition
of the Newton in place of shooting's step orthogonal to the flow: the base point :math:`z` is the
orbit's state whose mirror point :math:`-z` lies ``lock`` steps before an up marker,

.. math:: \varphi_{T/2}(-z) - z = 0, \qquad \tau(z, T) - \mathrm{lock}\,\frac{T}{2N} = 0,

with :math:`\tau` the kernel's event time of the marker and ``lock`` = K + ``PHASE``: the marker a
quarter of the way into its step, as far as can be from the kernel's merge rule (a grid point
closer than h/2 to the switch is merged into the stretched sub-step), which switches at 0 and 1/2
and makes the map kinky there; K whole steps of about a quarter period, so the base point is mid-arc
and stays (to a quarter of the first level's step) at one place of the orbit over all levels, where
one Jacobian serves all their Newtons. The residual is shooting's (:mod:`.shooting`) seen from the
mirror point, which is the same by the symmetry :math:`\varphi_{T/2}(-z) = -\varphi_{T/2}(z)`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .extrapolation import extrapolated, guarded
from .floquet import floquet
from .quantities import QUANTITIES, quantity_values
from .section import crossing
from .shooting import (DIVERGED, FAILED_NEWTON, FALSE, FEW_MARKERS, LOCKED, M_DIVERGED, M_NEV, M_NUP, M_TLAST,
                       N_METRICS, OK, ONE, SWITCHES, TRUE, advance, fd_columns, locked_residual, quasi_newton, resolved,
                       scales, section_runs, work_arrays)


#: the up marker's place in its step
PHASE = 0.25
#: the metrics run's steps beyond one period
METRIC_EXTRA = 3
#: The exponents of the locked levels' error, in the step, and the order taken for what is left.
EXPONENTS, NEXT_ORDER = (1.5, 2.5), 3.0
#: the first level's Newton takes a fresh Jacobian where its steps are below this (relative): the
#: multipliers' error from its base point is then below the first level's own (~1e-4, tested)
JACOBIAN_TOL = 1e-5
#: a relative error d of a level's orbit moves its power (quadratic in sigma) by ~2 d, the other
#: quantities by ~d: the factor on the Newton tolerance in the error estimate (:func:`series_error`;
#: tests/orbits/test_orbits_locked.py holds it on a fast actuator)
NEWTON_SENSITIVITY = 2.0
#: the factor on the table's guarded estimate (:func:`.extrapolation.guarded`), chosen so that no error
#: of the random STA loops of studies/orbits/README.md exceeds its estimate
SAFETY = 2.0
#: levels at most (N0 * 2^31 steps per half period: far past any max_steps)
MAX_LEVELS = 32


@njit(cache=True, error_model="numpy", inline="always")
def _shift(loop, bound, n, y, dt, N, work):
    """y with z moved dt >= 0 along the flow (a run from (z, +1) at steps of at most T/(2N)); past the
    switch z's mirror image, by the symmetry, so that z stays on the arc of mode +1. False if it diverged."""
    X, modes, marks, met, rec, count, _ = work
    d = y.shape[0] - 1
    if dt <= 0.0:
        return True
    steps = max(1, int(math.ceil(dt / (0.5 * y[d] / N))))
    if not advance(loop, bound, n, y[:d], ONE, dt, steps, FALSE, FALSE, work, 0.0):
        return False
    sign = 1.0 if modes[0] == 1 else -1.0
    for q in range(d):
        y[q] = sign * (X[q] if q < n else X[n])
    return True


@njit(cache=True, error_model="numpy", inline="always")
def _start(loop, bound, n, has_v, k2, y, N, tol, maxiter, work):
    """The locked orbit at N steps per half period from a guess y = (z, T) with z on the arc of mode +1:
    z moved along the flow until the marker lies ``lock`` = K + PHASE steps after its mirror point, K
    the whole steps of about a quarter period (mid-arc, where the flow map's Jacobian varies slowly
    along the orbit: it is the chord of every level after), then Newton from a forward-difference
    Jacobian (to ``tol``, < :data:`JACOBIAN_TOL`). y in place; returns (status, iterations, the
    Jacobian at the orbit: within JACOBIAN_TOL of it)."""
    m = y.shape[0]
    F = np.empty(m)
    nan = np.full((m, m), np.nan)
    fin, ok = locked_residual(loop, bound, n, y, 0.0, N, F, work)  # F[d] = tau
    if not fin:
        return DIVERGED, 0, nan
    if not ok:
        return FEW_MARKERS, 0, nan
    half = 0.5 * y[m - 1]
    lock = lock_of(N, N)
    if not _shift(loop, bound, n, y, (F[m - 1] - lock * half / N) % half, N, work):
        return DIVERGED, 0, nan
    fin, ok = locked_residual(loop, bound, n, y, lock, N, F, work)
    J = fd_columns(LOCKED, loop, bound, n, y, lock, N, F, scales(y, n, has_v, k2), work)
    if not (fin and np.all(np.isfinite(J))):
        return DIVERGED, 0, J
    # Broyden's steps from the guess's Jacobian converge slowly (a digit a step): Newton goes to
    # JACOBIAN_TOL with them, the Jacobian is then taken afresh there (if Newton moved), the chord of
    # the rest of the way and of every level after; its base is within JACOBIAN_TOL of the orbit
    status, it = quasi_newton(LOCKED, loop, bound, n, has_v, k2, y, lock, N, J, F, FALSE, ok, JACOBIAN_TOL, maxiter, work,
                              TRUE)
    if status != OK:
        return status, it, J
    if it > 1:
        J = fd_columns(LOCKED, loop, bound, n, y, lock, N, F, scales(y, n, has_v, k2), work)
        if not np.all(np.isfinite(J)):
            return DIVERGED, it, J
    chord = J.copy()
    status, more = quasi_newton(LOCKED, loop, bound, n, has_v, k2, y, lock, N, chord, F, FALSE, TRUE, tol, maxiter, work,
                                FALSE)
    return status, it + more, J


@njit(cache=True, error_model="numpy")
def lock_of(N, N0):
    """The lock of level N of a series from N0: about a quarter period of N0's whole steps (N0 // 2), the
    same time before the marker at every level (N / N0 times as many steps), the marker PHASE into its
    step; from one level to the next the base point moves by PHASE of a new step along the orbit."""
    return (N // N0) * (N0 // 2) + PHASE


@njit(cache=True, error_model="numpy", inline="always")
def _level(loop, bound, n, has_v, k2, y, N, chord, N0, delta, tol, maxiter, work):
    """The locked orbit at N steps per half period of the series from N0, from that at N / 2 (y, in
    place): z moved PHASE of a new step along the flow, plus the level before's correction ``delta``
    over 2^1.5 (the leading term of the series), then chord Newton from the Jacobian of level N0 (its
    lock row's T entry moved to this level; Broyden's updates did not converge faster here). ``delta``
    becomes this level's correction. Returns (status, iterations)."""
    m = y.shape[0]
    lock = lock_of(N, N0)
    if not _shift(loop, bound, n, y, PHASE * 0.5 * y[m - 1] / N, N, work):
        return DIVERGED, 0
    shifted = y.copy()
    y += delta * 2.0 ** -1.5
    J = chord.copy()
    J[m - 1, m - 1] += 0.5 * lock_of(N0, N0) / N0 - 0.5 * lock / N  # d/dT of -lock T / (2N)
    status, it = quasi_newton(LOCKED, loop, bound, n, has_v, k2, y, lock, N, J, np.empty(m), TRUE, FALSE, tol, maxiter,
                              work, FALSE)
    delta[:] = y - shifted
    return status, it


@njit(cache=True, error_model="numpy", inline="always")
def _measure(loop, bound, n, y, N, lock, met_out, sec, work):
    """The level's metrics and section state, from the orbit's grid point K = int(lock) - 1 steps after
    the mirror point (one run there; the split changes the orbit at rounding level only), 1.25 steps
    before the up marker: the kernel's metrics over one period and METRIC_EXTRA steps (two up markers,
    1.25 and 2N + 1.25 steps in, each in the merged step the orbit's run takes; the first harmonic's
    period given as T until the second measures it) into met_out, then the section runs before the
    first marker (:func:`.shooting.section_runs`) and their crossing (:func:`.section.crossing`; the
    marker level is 0): its time after the mirror point and state into sec (1 + d,). Returns a status:
    SWITCHES if the period holds other switches than the two the lock accounts for (their places in
    their steps would drift from level to level, and the series would not hold)."""
    X, modes, marks, met, rec, count, generic = work
    d = y.shape[0] - 1
    T = y[d]
    h = 0.5 * T / N
    K = int(lock) - 1
    if not advance(loop, bound, n, -y[:d], -ONE, K * h, K, FALSE, FALSE, work, 0.0):
        return DIVERGED
    ys = y.copy()  # section_runs starts from the mirror point of its y: -ys[:d] = the state at K
    for q in range(d):
        ys[q] = -(X[q] if q < n else X[n])
    steps = 2 * N + METRIC_EXTRA
    ok = advance(loop, bound, n, -ys[:d], -ONE, steps * h, steps, TRUE, TRUE, work, T)
    met_out[:] = met
    if not ok or met[M_NUP] < 2:
        return DIVERGED if met[M_DIVERGED] != 0.0 else FEW_MARKERS
    if met[M_NEV] != 3:  # up at 1.25 steps, down half a period on, up at 2N + 1.25: nothing else
        return SWITCHES
    # the first marker: the last one less the periods between (compiled._metrics)
    tt, ss, c = section_runs(loop, bound, n, ys, ONE, N, met[M_TLAST] - (met[M_NUP] - 1) * T,
                             generic)
    count[0] += c
    tt += K * h
    g = np.zeros(3)
    for k in range(3):
        for q in range(n):
            g[k] += ss[k, q] * loop[3][q]  # sigma = C x
    state, t = crossing(g[0], g[1], g[2], tt, ss)
    sec[0] = t
    sec[1:] = state
    return OK if np.all(np.isfinite(sec)) else DIVERGED


@njit(cache=True, error_model="numpy")
def _row(T, met, sec, out):
    """A level's values into ``out``: Newton's T, :func:`~.quantities.quantity_values`, the section time and state."""
    out[0] = T
    out[1:1 + len(QUANTITIES)] = quantity_values(met)
    out[1 + len(QUANTITIES):] = sec


@njit(cache=True, error_model="numpy")
def newton_term(levels, tol):
    """The relative error that ``levels`` levels' Newton errors (each below ``tol``) leave in their
    extrapolant: the absolute sum of its weights on the levels times :data:`NEWTON_SENSITIVITY` times tol."""
    coef, _, _ = extrapolated(np.eye(levels), np.array(EXPONENTS), NEXT_ORDER)  # the value's weights on the levels
    return NEWTON_SENSITIVITY * np.sum(np.abs(coef)) * tol


@njit(cache=True, error_model="numpy")
def series_error(rows, tol):
    """The extrapolation of the levels' ``rows`` (:func:`_row`; exponents :data:`EXPONENTS`, remainder of order
    :data:`NEXT_ORDER`) and the relative error estimate of each of :data:`~.quantities.QUANTITIES` (the
    period's: the larger of Newton's T's and the markers' period's): the table's, guarded
    (:func:`.extrapolation.guarded`, :data:`SAFETY`), plus the levels' Newton errors (each below
    ``tol``, relative) through the table's coefficients (their absolute sum, 2.99 for two
    eliminations) times :data:`NEWTON_SENSITIVITY`. Returns (value, error (4,))."""
    value, err = guarded(rows, np.array(EXPONENTS), NEXT_ORDER, SAFETY)
    rel = err / np.maximum(np.abs(value), 1e-300) + newton_term(rows.shape[0], tol)
    out = rel[1:1 + len(QUANTITIES)].copy()
    out[0] = max(out[0], rel[0])
    return value, out


@njit(cache=True, error_model="numpy")
def locked_levels(loop, bound, n, has_v, k2, y, N0, first, rtol, max_steps, tol, maxiter, generic):
    """Locked levels of the series from N0 steps per half period (doubled until the loop is resolved,
    :func:`.shooting.resolved`) from the guess y (the first by
    :func:`_start`, whose Jacobian J is the chord of the others, :func:`_level`), each measured, until
    the extrapolation's error estimate (:func:`series_error`) is below ``rtol`` for every quantity or
    the next level would pass ``max_steps``, after at least ``first`` levels (two where max_steps allows
    fewer); ``generic``: :func:`.shooting.kernel_paths`. y in place (the finest
    level's orbit). Returns (status, the last level's N, iterations, the levels' rows (levels, 6 + d:
    :func:`_row`), their extrapolation, its error (4,), the multipliers and half-period multipliers
    (:func:`~.floquet.floquet`, from J), kernel steps)."""
    work = work_arrays(n, generic)
    d = y.shape[0] - 1
    N0 = resolved(loop[0], y[d], N0, max_steps)
    levels = 1
    while levels < first and N0 << levels <= max_steps:
        levels += 1
    first = max(2, levels)
    rows = np.full((MAX_LEVELS, 2 + len(QUANTITIES) + d), np.nan)
    met, sec = np.full(N_METRICS, np.nan), np.full(1 + d, np.nan)
    delta = np.zeros(d + 1)
    value, err = np.full(rows.shape[1], np.nan), np.full(len(QUANTITIES), np.nan)
    J = np.zeros((d + 1, d + 1))
    none = np.zeros(0, np.complex128)
    N, iters = 0, 0
    for lev in range(MAX_LEVELS):
        if N == 0:
            N = N0
            status, it, J = _start(loop, bound, n, has_v, k2, y, N, tol, maxiter, work)
        else:
            N *= 2
            status, it = _level(loop, bound, n, has_v, k2, y, N, J, N0, delta, tol, maxiter, work)
        iters += it
        if status == OK:
            status = _measure(loop, bound, n, y, N, lock_of(N, N0), met, sec, work)
        if status != OK:
            return status, N, iters, rows[:lev], value, err, none, none, work[5][0]
        _row(y[d], met, sec, rows[lev])
        if lev + 1 >= first:
            value, err = series_error(rows[:lev + 1], tol)
            if np.max(err) <= rtol or 2 * N > max_steps:
                # the Jacobian of shooting's G = phi_{T/2}(z) + z is minus the locked residual's first d rows
                lam, half = floquet(-J[:d, :], TRUE)
                return status, N, iters, rows[:lev + 1], value, err, lam, half, work[5][0]
    return FAILED_NEWTON, N, iters, rows, value, err, none, none, work[5][0]

"""The compiled shootings' Newton, in numba: forward-difference Jacobians and Broyden's quasi-Newton,
one implementation for the unlocked levels (:mod:`.compiled_levels`: shooting's residual, the step
orthogonal to the flow) and the phase-locked ones (:mod:`.phase_lock`: the square system with the
phase condition), chosen by ``kind``. (A residual passed in as a function would do the same, but a
numba function that takes one cannot be cached.)
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .compiled import (DIVERGED, FAILED_NEWTON, FD_STEP, NOISE_FLOOR, OK, WRONG_MODE, _newton_step, _residual,
                       locked_residual, locked_step, scales)

__all__ = ["fd_columns", "quasi_newton", "UNLOCKED", "LOCKED"]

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
def quasi_newton(kind, loop, bound, n, has_v, k2, y, arg, N, J, G, ok, tol, maxiter, work, update):
    """Quasi-Newton at N steps per half period from y with the Jacobian J (updated by Broyden's
    formula if ``update``, evaluated afresh where a step does not halve the residual); y, J and G in
    place. ``ok``: None to evaluate G at y first, else whether G (given) ends in the right mode.

    It stops at the first point whose Newton step is below ``tol`` relative (or below the noise
    floor and no longer shrinking), without taking that step or evaluating a residual after it: y
    is then within the tolerance of the level's orbit, and G is the residual at y. Returns
    (status, iterations)."""
    rows, cols = J.shape[0], y.shape[0]
    Gn = np.empty(rows)
    if ok is None:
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

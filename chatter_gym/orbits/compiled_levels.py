"""The unlocked compiled levels (:mod:`.compiled`'s runs, :mod:`.quasi_newton`'s Newton): the symmetric
orbit at levels of N, 2N, ... steps per half period solved from (nearly) the same point, its
forward-difference Jacobian and the grid-phase probe; what ``orbit(method="compiled")`` runs for the
relay and for rho other than 1/2 (:mod:`.compiled_orbit`)."""

from __future__ import annotations

import numpy as np
from numba import njit

from .compiled import DIVERGED, N_METRICS, OK, _advance, _metrics, _residual, _work, scales
from .quasi_newton import UNLOCKED, fd_columns, quasi_newton

__all__ = ["core_levels", "fd_jacobian", "phase_probe"]


@njit(cache=True, error_model="numpy")
def core_levels(loop, bound, n, has_v, k2, y, mode, N, levels, J, tol, pre_tol, maxiter, pre):
    """Newton and metrics at ``levels`` levels of N, 2N, ... steps per half period from y, in place.

    ``pre``: first a Newton to ``pre_tol`` at N/2 from a forward-difference Jacobian at y (a first
    guess), then a fresh one J at its orbit, from which every level's Newton starts (chord and
    Broyden steps, on a copy); else J is that one (from a call before). Returns (status, levels
    done, iterations, met (levels, N_METRICS), the first up marker after each level's mirror point
    (levels,), J, kernel steps run)."""
    d = y.shape[0] - 1
    work = _work(n)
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
        status, it = quasi_newton(UNLOCKED, loop, bound, n, has_v, k2, y, mode, h, J, G, ok, pre_tol,
                                  maxiter, work, True)
        iters += it
        if status != OK:
            return status, 0, iters, mets, marks, J, work[5][0]
        J = fd_columns(UNLOCKED, loop, bound, n, y, mode, h, G, scales(y, n, has_v, k2), work)
    chord = J.copy()  # Newton updates its Jacobian in place; J stays the difference quotient
    for lev in range(levels):
        M = N << lev
        status, it = quasi_newton(UNLOCKED, loop, bound, n, has_v, k2, y, mode, M, chord, G, None, tol,
                                  maxiter, work, True)
        iters += it
        if status != OK:
            return status, lev, iters, mets, marks, J, work[5][0]
        status, marks[lev] = _metrics(loop, bound, n, y, mode, M, mets[lev], work)
        if status != OK:
            return status, lev, iters, mets, marks, J, work[5][0]
    return OK, levels, iters, mets, marks, J, work[5][0]



@njit(cache=True, error_model="numpy")
def fd_jacobian(loop, bound, n, has_v, k2, y, mode, N):
    """The forward-difference Jacobian of the half-period residual at y, N steps per half period,
    and the kernel steps run (NaN entries if a run diverged)."""
    work = _work(n)
    G = np.empty(y.shape[0] - 1)
    _residual(loop, bound, n, y, mode, N, G, work)
    return fd_columns(UNLOCKED, loop, bound, n, y, mode, N, G, scales(y, n, has_v, k2), work), work[5][0]



@njit(cache=True, error_model="numpy")
def phase_probe(loop, bound, n, has_v, k2, y, mode, N, J, tol, maxiter):
    """The orbit solved again at N steps per half period with the step grid shifted by half a step
    along it (from the point half a step after y, J as chord), and its metrics: the grid-phase part of
    the error (``levels.phase_spread``). Returns (status, met, kernel steps)."""
    work = _work(n)
    X, modes, marks, met, rec, count = work
    d = y.shape[0] - 1
    ys = y.copy()
    met_out = np.full(N_METRICS, np.nan)
    if not _advance(loop, bound, n, y[:d], mode, 0.25 * y[d] / N, 1, False, False, X, modes, marks, met, rec, count):
        return DIVERGED, met_out, count[0]
    for q in range(d):
        ys[q] = X[q] if q < n else X[n]
    G = np.empty(d)
    status, _ = quasi_newton(UNLOCKED, loop, bound, n, has_v, k2, ys, mode, N, J.copy(), G, None, tol,
                             maxiter, work, True)
    if status == OK:
        status, _ = _metrics(loop, bound, n, ys, mode, N, met_out, work)
    return status, met_out, count[0]

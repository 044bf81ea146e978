r"""The one simulation kernel: a batch of sliding-mode loops advanced in a single numba call.

Every loop in the batch is the linear system (actuator and plant, realised in state space)

.. math::

    \dot X = A X + B_u u + B_F F(t), \qquad \sigma = C X, \qquad
    F(t) = \alpha \sin(\Omega t + \phi),

closed by the unified controller

.. math::

    u = -M\,r(\sigma) - k_1 s\,|\sigma|^{\rho} + v, \qquad \dot v = -k_2 s,

where :math:`s \in \{-1, 0, +1\}` is the discrete *mode*: ``sign(sigma)`` for super-twisting,
power-fractional control and the ideal relay; the relay state for a relay with hysteresis
(``b > 0``); and the region (``0`` inside the layer) for the boundary layer ``eps > 0``, where
:math:`r = \sigma/\varepsilon` if :math:`s = 0` and :math:`r = s` otherwise.  FOSMC has
:math:`k_1 = k_2 = 0`, STA :math:`M = 0`, PFSM :math:`M = k_2 = 0`, :math:`k_1 = \beta`.

Accuracy
--------
Within a mode the vector field is smooth, so a classical RK4 step is 4th order.  The mode only
changes at *events* (the zero of an affine event function :math:`g(\sigma)` of the mode), which
are located inside the step: a Hermite-cubic first guess, then safeguarded Newton iterations on
the re-integrated sub-step, to ``event_rtol`` of it (1e-13, machine precision, unless a caller asks
for less, as the env does).  A double crossing inside one step is caught from the Hermite cubic of
:math:`g`.  The term :math:`|\sigma|^{\rho}` is not smooth in time at an
event (:math:`\sim |t-t_e|^{\rho}`), which would cap RK4 at order :math:`1+\rho`; sub-steps that
start or end at such an event are therefore integrated in a stretched variable
:math:`t = t_a + H\,I_\theta(m, m)` (regularised incomplete beta, :math:`I_\theta \sim \theta^m` at both
ends) with :math:`m\rho` integral, in which the integrand is smooth again.

Measurements (streamed; nothing but an optional decimated record is stored)
-----------------------------------------------------------------------------
From the first grid point at or after ``t_meas``: sup/max/min of :math:`\sigma` (grid points plus
the Hermite-interpolated extrema between them) and :math:`R = \int (\dot\sigma)^2 dt`.  Between
*up markers* (the event that enters mode ``+1``: the upward zero crossing for an ideal switch)
after ``t_meas``: their count and times and :math:`Q = \int(\dot\sigma)^2 dt` over whole periods, and
the first-harmonic amplitude of :math:`\sigma` on each period, projected on the previous period.
"""


from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .careful import _careful_step
from .careful3 import _careful_step3
from .fast import _fast_steps, _fast_steps3
from .field import _control, _disturbance, _o_ctrl, _o_cu, _o_du, _o_dist, _rhs_at, pack_parameters
from .layout import (ACC_R, C_B, C_EPS, C_K1, C_MSUB, E_R, E_V, GRID_SNAP, K_TMARK, K_TPREV, M_DIVERGED, M_MAX, M_MIN,
                     M_NUP, M_R, M_SUP, M_TDIV, M_TEND, M_TFIRST, M_TLAST, M_TR0, N_EXTRA, N_METRICS, N_ROWS,
                     R_FA, R_Z, STATUS_DIVERGED, STATUS_REACHED, TRUE, ZERO, FALSE)


@njit(cache=True, error_model="numpy", inline="always")
def _first_measured_step(t0, h, nsteps, tmeas):
    """Index of the first grid point at or after tmeas (nsteps + 1: never in this run)."""
    if tmeas <= t0:
        return 0
    if tmeas - t0 <= nsteps * h:
        return int(math.ceil((tmeas - t0) / h - GRID_SNAP))
    return nsteps + 1


@njit(cache=True, error_model="numpy", inline="always")
def _reset_metrics(met):
    for q in range(N_METRICS):
        met[q] = 0.0
    met[M_MAX] = -np.inf
    met[M_MIN] = np.inf
    met[M_TFIRST] = np.nan
    met[M_TLAST] = np.nan
    met[M_TR0] = np.nan


@njit(cache=True, error_model="numpy", inline="always")
def _open_window(W, P, n, met, t, sig, mode, acc, tmark, tprev):
    """The measurement window opens at grid time t: R from 0, the extrema from sigma(t).
    Returns (sigma, dsigma) with the accumulators ``acc`` active."""
    met[M_TR0] = t
    W[R_Z, n + E_R] = 0.0
    met[M_SUP] = max(met[M_SUP], abs(sig))
    met[M_MAX] = max(met[M_MAX], sig)
    met[M_MIN] = min(met[M_MIN], sig)
    return _rhs_at(W, R_Z, R_FA, P, n, t, _disturbance(P, n, t), mode, acc, tmark, tprev, -1.0)


@njit(cache=True, error_model="numpy", inline="always")
def _record_sample(W, P, n, rec, r, t, sig, mode):
    """Row r of the record: [t, sigma, u, ubar] (dropped beyond the record's length)."""
    if r < rec.shape[0]:
        u = _control(W, R_Z, sig, P, n, mode)
        ub = P[_o_du(n)] * u
        for c in range(n):
            ub += P[_o_cu(n) + c] * W[R_Z, c]
        rec[r, 0] = t
        rec[r, 1] = sig
        rec[r, 2] = u
        rec[r, 3] = ub


@njit(cache=True, error_model="numpy", inline="always")
def _next_stop(k, nsteps, kmeas, rec_every):
    """The next bookkeeping point after k: the end, the window's opening or a record sample."""
    k_stop = nsteps
    if kmeas > k:
        k_stop = min(k_stop, kmeas)
    if rec_every > 0:
        k_stop = min(k_stop, (k // rec_every + 1) * rec_every)
    return k_stop


#: The state dimension of the loops that take the scalar path (the paper's loop and its kin).
SCALAR_STATES = 3


@njit(cache=True, error_model="numpy")
def scalar_path(n):
    """Whether a loop of state dimension n takes the scalar fast path and careful step (the same
    numbers as the generic ones, bit for bit: tests/sim/test_sim_scalar_path.py)."""
    return n == SCALAR_STATES


@njit(cache=True, error_model="numpy", inline="always")
def _run_one(X, modes, marks, loop, t0, h, nsteps, tmeas, bound, rec, rec_every, met, n, harmonic, event_rtol, scalar,
             generic):
    """Advance one loop (``loop`` = its rows of A, Bu, Bf, C, Cu, Du, ctrl, dist; state dimension
    n; ``bound`` its divergence bounds, laid out as a state row) by nsteps grid steps in place.
    ``event_rtol``: Newton on an event's time stops at an update below event_rtol times the sub-step
    (layout's NEWTON_RTOL, 1e-13, for an event located to rounding; see ``LoopBatch.advance``).
    ``scalar`` and ``generic``: the paths compiled, each layout's TRUE or None. ``scalar`` TRUE:
    3-state loops take the fast path and careful step on scalars; None: every loop takes the
    generic ones (the reference the scalar ones are tested against bit for bit). ``generic`` None:
    the loop is a 3-state one on the scalar path; TRUE: any loop. Numba prunes the branches that a
    None argument or a constant decides, so a call compiles only the paths its loops take; it does
    not prune on an argument that is TRUE (its value is not known when it compiles), hence the
    entry points' constants (:func:`kernels`)."""
    # n: this loop's own state dimension, so that its arithmetic does not depend on the padding
    # to the batch's largest loop (a loop gives the same bits alone or in any batch)
    npad = X.shape[0] - 1
    # P and W are allocated here, not passed in: the compiler then knows that they do not alias,
    # and keeps parameters in registers across stores to W (passing P in cost ~15% of the time)
    A, Bu, Bf, C, Cu, Du, ctrl, dist = loop
    P = np.zeros(_o_dist(n) + 3)
    pack_parameters(A, Bu, Bf, C, Cu, Du, ctrl, dist, P, n)
    W = np.zeros((N_ROWS, n + N_EXTRA))
    for q in range(n):
        W[R_Z, q] = X[q]
    W[R_Z, n + E_V] = X[npad]
    ok = _o_ctrl(n)
    mode = modes[0]
    tmark, tprev = marks[K_TMARK], marks[K_TPREV]
    msub_sing = int(P[ok + C_MSUB]) if P[ok + C_K1] > 0.0 else 0
    zero_event = P[ok + C_EPS] == 0.0 and P[ok + C_B] == 0.0
    _reset_metrics(met)
    kmeas = _first_measured_step(t0, h, nsteps, tmeas)
    # (the constants as layout.ZERO, FALSE: a literal 0 or False would compile the callees once more,
    # for the literal type of the first pass of type inference)
    aq, ar, ah = FALSE, FALSE, FALSE  # accumulating Q (whole periods), R (window), the harmonic
    acc = ZERO  # their bit mask
    nup = ZERO
    sing_start = FALSE
    t = t0
    sig, dsig = _rhs_at(W, R_Z, R_FA, P, n, t, _disturbance(P, n, t), mode, acc, tmark, tprev, -1.0)
    k = ZERO
    while True:
        t = t0 + k * h
        if k == kmeas:
            ar = True
            acc |= ACC_R
            sig, dsig = _open_window(W, P, n, met, t, sig, mode, acc, tmark, tprev)
        if rec_every > 0 and k % rec_every == 0:
            _record_sample(W, P, n, rec, k // rec_every, t, sig, mode)
        if k >= nsteps:
            break
        # fast path: plain RK4 steps up to the next bookkeeping point or the first step that needs
        # care (an event, a possible double crossing, an event due just after the grid point)
        k_stop = _next_stop(k, nsteps, kmeas, rec_every)
        if generic is None:
            k, sig, dsig, status = _fast_steps3(W, P, k, k_stop, t0, h, mode, acc, tmark, tprev, met, ar,
                                                bound, msub_sing > 0)
        elif scalar is None:
            k, sig, dsig, status = _fast_steps(W, P, n, k, k_stop, t0, h, mode, acc, tmark, tprev, met, ar,
                                               bound, msub_sing > 0)
        elif scalar_path(n):
            k, sig, dsig, status = _fast_steps3(W, P, k, k_stop, t0, h, mode, acc, tmark, tprev, met, ar,
                                                bound, msub_sing > 0)
        else:
            k, sig, dsig, status = _fast_steps(W, P, n, k, k_stop, t0, h, mode, acc, tmark, tprev, met, ar,
                                               bound, msub_sing > 0)
        if status == STATUS_DIVERGED:
            met[M_DIVERGED] = 1.0
            met[M_TDIV] = t0 + k * h
            break
        if status == STATUS_REACHED:
            continue
        t = t0 + k * h
        kt = k + 1  # merging two grid steps only where no bookkeeping falls on the skipped point
        can_merge = msub_sing > 0 and kt < nsteps and kt != kmeas and not (rec_every > 0 and kt % rec_every == 0)
        if generic is None:
            kt, sig, dsig, mode, acc, tmark, tprev, nup, aq, ah, sing_start = _careful_step3(
                W, P, met, k, t0, h, can_merge, sig, dsig, mode, acc, tmark, tprev, nup, aq, ar, ah, sing_start,
                msub_sing, zero_event, tmeas, bound, harmonic, event_rtol)
        elif scalar is None:
            kt, sig, dsig, mode, acc, tmark, tprev, nup, aq, ah, sing_start = _careful_step(
                W, P, n, met, k, t0, h, can_merge, sig, dsig, mode, acc, tmark, tprev, nup, aq, ar, ah, sing_start,
                msub_sing, zero_event, tmeas, bound, harmonic, event_rtol)
        elif scalar_path(n):
            kt, sig, dsig, mode, acc, tmark, tprev, nup, aq, ah, sing_start = _careful_step3(
                W, P, met, k, t0, h, can_merge, sig, dsig, mode, acc, tmark, tprev, nup, aq, ar, ah, sing_start,
                msub_sing, zero_event, tmeas, bound, harmonic, event_rtol)
        else:
            kt, sig, dsig, mode, acc, tmark, tprev, nup, aq, ah, sing_start = _careful_step(
                W, P, n, met, k, t0, h, can_merge, sig, dsig, mode, acc, tmark, tprev, nup, aq, ar, ah, sing_start,
                msub_sing, zero_event, tmeas, bound, harmonic, event_rtol)
        if met[M_DIVERGED] != 0.0:
            break
        k = kt
    met[M_NUP] = nup
    met[M_R] = W[R_Z, n + E_R]
    met[M_TEND] = t
    for q in range(n):
        X[q] = W[R_Z, q]
    X[npad] = W[R_Z, n + E_V]
    modes[0] = mode
    marks[K_TMARK] = tmark
    marks[K_TPREV] = tprev


@njit(cache=True, error_model="numpy", parallel=True)
def run_batch(X, modes, marks, A, Bu, Bf, C, Cu, Du, ctrl, dist, t0, h, nsteps, tmeas, bounds,
              rec, rec_every, met, nx, harmonic, event_rtol, generic, order, starts):
    """Advance every loop of the batch in place, loops spread over the cores (see the module
    docstring): part ``p`` (one per thread) runs loops ``order[starts[p]:starts[p + 1]]`` one
    after the other, so the caller balances the parts (the loops' costs differ by 100x).

    Shapes (N loops, n states padded with zeros): ``X (N, n+1)`` = [linear state, v];
    ``modes (N,)`` int64; ``marks (N, 2)`` = [last up-marker time, previous period];
    ``A (N, n, n)``; ``Bu, Bf, C, Cu (N, n)``; ``Du (N,)``; ``ctrl (N, 7)``;
    ``dist (N, 3)`` = [alpha, Omega, phase]; ``t0, h, tmeas (N,)``; ``nsteps (N,)`` int64;
    ``rec (N, R, 4)`` = [t, sigma, u, ubar] every ``rec_every`` steps (0: none);
    ``met (N, 16)`` output metrics; ``nx (N,)`` int64 each loop's own state dimension;
    ``bounds (N, n+1)`` the divergence bound of each state component of each loop, laid out as a
    state row (loop i: its ``nx[i]`` states, then ``v``);
    ``harmonic``: accumulate the first harmonic (two accumulators, their phase rotated) or not;
    ``event_rtol``: the events' Newton tolerance relative to the sub-step (:func:`_run_one`);
    ``generic``: layout's TRUE, or None for a batch of 3-state loops only (every ``nx`` 3), which
    numba compiles as a separate specialisation without the generic paths (the same per-loop code on
    the scalar path, so the same bits; a shorter first compile; a batch with no 3-state loop calls
    :func:`run_batch_generic`);
    ``order (N,)`` int64 a permutation of the loops, ``starts (P+1,)`` int64 the parts' bounds in it.
    """
    for p in prange(starts.shape[0] - 1):
        for j in range(starts[p], starts[p + 1]):
            i = order[j]
            _run_one(X[i], modes[i:i + 1], marks[i], (A[i], Bu[i], Bf[i], C[i], Cu[i], Du[i], ctrl[i], dist[i]),
                     t0[i], h[i], nsteps[i], tmeas[i], bounds[i], rec[i], rec_every, met[i], nx[i], harmonic, event_rtol,
                     TRUE, generic)


@njit(cache=True, error_model="numpy", parallel=True)
def run_batch_generic(X, modes, marks, A, Bu, Bf, C, Cu, Du, ctrl, dist, t0, h, nsteps, tmeas, bounds,
                      rec, rec_every, met, nx, harmonic, event_rtol, order, starts):
    """:func:`run_batch` on the generic path alone, for a batch with no 3-state loop: the scalar
    path is not compiled. Its own function because numba prunes a path only on a constant or a None
    argument (``_run_one``'s ``scalar`` is None here), not on an argument that is TRUE."""
    for p in prange(starts.shape[0] - 1):
        for j in range(starts[p], starts[p + 1]):
            i = order[j]
            _run_one(X[i], modes[i:i + 1], marks[i], (A[i], Bu[i], Bf[i], C[i], Cu[i], Du[i], ctrl[i], dist[i]),
                     t0[i], h[i], nsteps[i], tmeas[i], bounds[i], rec[i], rec_every, met[i], nx[i], harmonic, event_rtol,
                     None, TRUE)


@njit(cache=True, error_model="numpy")
def run_batch_serial(X, modes, marks, A, Bu, Bf, C, Cu, Du, ctrl, dist, t0, h, nsteps, tmeas, bounds,
                     rec, rec_every, met, nx, harmonic, event_rtol, generic):
    """:func:`run_batch` on one thread: same per-loop code, so bit-identical results, without the
    thread-pool launch (which costs more than a small batch's work)."""
    for i in range(X.shape[0]):
        _run_one(X[i], modes[i:i + 1], marks[i], (A[i], Bu[i], Bf[i], C[i], Cu[i], Du[i], ctrl[i], dist[i]), t0[i],
                 h[i], nsteps[i], tmeas[i], bounds[i], rec[i], rec_every, met[i], nx[i], harmonic, event_rtol,
                 TRUE, generic)


@njit(cache=True, error_model="numpy")
def run_batch_serial_generic(X, modes, marks, A, Bu, Bf, C, Cu, Du, ctrl, dist, t0, h, nsteps, tmeas, bounds,
                             rec, rec_every, met, nx, harmonic, event_rtol):
    """:func:`run_batch_generic` on one thread: the generic fast path and careful step for every
    loop (a batch with no 3-state loop, and the reference the scalar ones are tested against)."""
    for i in range(X.shape[0]):
        _run_one(X[i], modes[i:i + 1], marks[i], (A[i], Bu[i], Bf[i], C[i], Cu[i], Du[i], ctrl[i], dist[i]), t0[i],
                 h[i], nsteps[i], tmeas[i], bounds[i], rec[i], rec_every, met[i], nx[i], harmonic, event_rtol,
                 None, TRUE)


def kernels(nx) -> tuple:
    """``(serial, pool, paths)`` for a batch of loops of state dimensions ``nx``: the entry points
    and the arguments after ``event_rtol`` that compile only the paths the loops take (the generic
    variants where no loop takes the scalar path; ``generic`` None where every loop does)."""
    scalar = np.asarray(nx) == SCALAR_STATES  # scalar_path, on the batch at once (this runs every advance)
    if not scalar.any():
        return run_batch_serial_generic, run_batch_generic, ()
    return run_batch_serial, run_batch, (None if scalar.all() else TRUE,)

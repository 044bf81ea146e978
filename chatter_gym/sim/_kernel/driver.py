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
are located inside the step to machine precision: a Hermite-cubic first guess, then safeguarded
Newton iterations on the re-integrated sub-step.  A double crossing inside one step is caught
from the Hermite cubic of :math:`g`.  The term :math:`|\sigma|^{\rho}` is not smooth in time at an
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

from .events import _cubic_root, _dip_below, _event_fn, _hermite, _next_mode, _track_extrema
from .fast import _fast_steps, _fast_steps3
from .field import _control, _disturbance, _ok, _rhs, pack_parameters
from .layout import (
    _MAX_EVENTS_PER_STEP,
    _MAX_NEWTON,
    C_B,
    C_EPS,
    C_K1,
    C_MSUB,
    K_TMARK,
    K_TPREV,
    M_DIVERGED,
    M_HCNT,
    M_HSUM,
    M_MAX,
    M_MIN,
    M_NEV,
    M_NUP,
    M_Q,
    M_R,
    M_SUP,
    M_TDIV,
    M_TEND,
    M_TFIRST,
    M_TLAST,
    M_TR0,
    M_ZENO,
    N_CTRL,
    N_EXTRA,
    N_METRICS,
    N_ROWS,
    R_FA,
    R_FB,
    R_FC,
    R_Z,
    R_ZB,
    R_ZC,
)
from .steps import _copy_row
from .stretch import _advance


@njit(cache=True, error_model="numpy")
def _run_one(X, modes, marks, A, Bu, Bf, C, Cu, Du, ctrl, dist, t0, h, nsteps, tmeas, bound,
             rec, rec_every, met, n, harmonic):
    # n: this loop's own state dimension, so that its arithmetic does not depend on the padding
    # to the batch's largest loop (a loop gives the same bits alone or in any batch)
    npad = X.shape[0] - 1
    nz = n + N_EXTRA
    W = np.zeros((N_ROWS, nz))
    P = np.zeros(_ok(n) + N_CTRL + 3)
    pack_parameters(A, Bu, Bf, C, Cu, Du, ctrl, dist, P, n)
    for q in range(n):
        W[R_Z, q] = X[q]
    W[R_Z, n] = X[npad]
    ok = _ok(n)
    mode = modes[0]
    tmark, tprev = marks[K_TMARK], marks[K_TPREV]
    msub_sing = int(P[ok + C_MSUB]) if P[ok + C_K1] > 0.0 else 0
    zero_event = P[ok + C_EPS] == 0.0 and P[ok + C_B] == 0.0
    for q in range(N_METRICS):
        met[q] = 0.0
    met[M_MAX] = -np.inf
    met[M_MIN] = np.inf
    met[M_TFIRST] = np.nan
    met[M_TLAST] = np.nan
    met[M_TR0] = np.nan
    kmeas = nsteps + 1  # never, unless tmeas falls inside the run
    if tmeas <= t0:
        kmeas = 0
    elif tmeas - t0 <= nsteps * h:
        kmeas = int(math.ceil((tmeas - t0) / h - 1e-9))
    aq = False
    ar = False
    ah = False
    acc = 0  # bit mask of the active accumulators: 1 Q (whole periods), 2 R (window), 4 harmonic
    nup = 0
    sing_start = False
    t = t0
    sig, dsig = _rhs(W, R_Z, R_FA, P, n, t, _disturbance(P, n, t), mode, acc, tmark, tprev, -1.0)
    nrec = rec.shape[0]
    k = 0
    while True:
        t = t0 + k * h
        if k == kmeas:
            ar = True
            acc |= 2
            met[M_TR0] = t
            W[R_Z, n + 2] = 0.0
            met[M_SUP] = max(met[M_SUP], abs(sig))
            met[M_MAX] = max(met[M_MAX], sig)
            met[M_MIN] = min(met[M_MIN], sig)
            sig, dsig = _rhs(W, R_Z, R_FA, P, n, t, _disturbance(P, n, t), mode, acc, tmark, tprev, -1.0)
        if rec_every > 0 and k % rec_every == 0:
            r = k // rec_every
            if r < nrec:
                u = _control(W, R_Z, sig, P, n, mode)
                ub = P[n * n + 4 * n] * u
                for c in range(n):
                    ub += P[n * n + 3 * n + c] * W[R_Z, c]
                rec[r, 0] = t
                rec[r, 1] = sig
                rec[r, 2] = u
                rec[r, 3] = ub
        if k >= nsteps:
            break
        # fast path: plain RK4 steps up to the next bookkeeping point or the first step that needs
        # care (an event, a possible double crossing, an event due just after the grid point)
        k_stop = nsteps
        if kmeas > k:
            k_stop = min(k_stop, kmeas)
        if rec_every > 0:
            k_stop = min(k_stop, (k // rec_every + 1) * rec_every)
        if n == 3:
            k, sig, dsig, status = _fast_steps3(W, P, k, k_stop, t0, h, mode, acc, tmark, tprev, met, ar,
                                                bound, msub_sing > 0)
        else:
            k, sig, dsig, status = _fast_steps(W, P, n, k, k_stop, t0, h, mode, acc, tmark, tprev, met, ar,
                                               bound, msub_sing > 0)
        if status == 2:
            met[M_DIVERGED] = 1.0
            met[M_TDIV] = t0 + k * h
            break
        if status == 0:
            continue
        # ---- general handler for the grid step k -> k + 1 (or k + 2 when merged)
        t = t0 + k * h
        kt = k + 1
        # Near an event with the |sigma|^rho term, a grid point closer to the event than h/2 would
        # put a regular RK4 step next to the singularity; merge two grid steps instead (only where
        # no bookkeeping falls on the skipped point).
        can_merge = msub_sing > 0 and kt < nsteps and kt != kmeas and not (rec_every > 0 and kt % rec_every == 0)
        t_target = t0 + kt * h
        ta = t
        nev = 0
        while True:
            H = t_target - ta
            if H <= 0.0:
                break
            if can_merge and sing_start and H < 0.5 * h:
                kt += 1
                t_target = t0 + kt * h
                can_merge = False
                continue
            ms = msub_sing if sing_start else 0
            nth = 2 * ms if H > 1.01 * h else ms
            sb, db = _advance(W, R_Z, R_FA, R_ZB, R_FB, ta, H, ms, nth, sing_start, False, P, n, mode, acc,
                              tmark, tprev)
            cg, dg = _event_fn(mode, sb, P, n)
            ga = cg * sig + dg
            gb = cg * sb + dg
            xhi = 1.0
            event = gb <= 0.0
            if not event:
                # g dips and recovers inside the step: a double crossing, seen on the cubic
                event, xhi = _dip_below(ga, cg * dsig, gb, cg * db, H)
            if not event and can_merge and cg * db < 0.0 and gb < -0.5 * h * cg * db:
                # an event is due within h/2 after this grid point: take it inside a merged step
                kt += 1
                t_target = t0 + kt * h
                can_merge = False
                continue
            if event and nev >= _MAX_EVENTS_PER_STEP:
                # Zeno-like switching (a real sliding mode): freeze the mode over the rest of the step
                met[M_ZENO] += 1.0
                event = False
            bad = not (np.isfinite(sb) and np.isfinite(db))
            for q in range(n + 1):
                if not (abs(W[R_ZB, q]) <= bound):
                    bad = True
            if bad:
                met[M_DIVERGED] = 1.0
                met[M_TDIV] = ta
                break
            if not event:
                if ar:
                    _track_extrema(met, sig, dsig, sb, db, H)
                _copy_row(W, R_ZB, R_Z)
                _copy_row(W, R_FB, R_FA)
                sig, dsig = sb, db
                sing_start = False
                if nev >= _MAX_EVENTS_PER_STEP:
                    # leave the frozen-mode stretch in the mode that sigma's side calls for
                    g2c, g2d = _event_fn(mode, sig, P, n)
                    if g2c * sig + g2d <= 0.0:
                        mode = _next_mode(mode, sig, P, n)
                        sig, dsig = _rhs(W, R_Z, R_FA, P, n, t_target, _disturbance(P, n, t_target), mode,
                                         acc, tmark, tprev, -1.0)
                break
            # ---- locate the event time ta + tau by safeguarded Newton on the re-integrated step
            me = msub_sing if (sing_start or zero_event) else 0
            c0, c1, c2, c3 = _hermite(ga, cg * dsig, gb, cg * db, H)
            x = 0.0 if ga <= 0.0 else _cubic_root(c0, c1, c2, c3, 0.0, xhi)
            lo, hi = 0.0, xhi * H
            tau = x * H
            sc, dc = sig, dsig
            for _it in range(_MAX_NEWTON):
                if tau <= 0.0:
                    _copy_row(W, R_Z, R_ZC)
                    _copy_row(W, R_FA, R_FC)
                    sc, dc = sig, dsig
                else:
                    nthe = 2 * me if tau > 1.01 * h else me
                    sc, dc = _advance(W, R_Z, R_FA, R_ZC, R_FC, ta, tau, me, nthe, sing_start, zero_event,
                                      P, n, mode, acc, tmark, tprev)
                gc = cg * sc + dg
                if gc > 0.0:
                    lo = tau
                else:
                    hi = tau
                slope = cg * dc
                tn = tau - gc / slope if slope != 0.0 else 0.5 * (lo + hi)
                if not (lo <= tn <= hi):
                    tn = 0.5 * (lo + hi)
                if abs(tn - tau) <= 1e-13 * H + 2e-16 * abs(ta):
                    break
                tau = tn
            if gb > 0.0 and gc > 1e-9 * max(ga, gb):
                # the cubic's dip was not a real double crossing: take the step as it was
                if ar:
                    _track_extrema(met, sig, dsig, sb, db, H)
                _copy_row(W, R_ZB, R_Z)
                _copy_row(W, R_FB, R_FA)
                sig, dsig = sb, db
                sing_start = False
                break
            te = ta + tau
            if ar:
                _track_extrema(met, sig, dsig, sc, dc, tau)
            _copy_row(W, R_ZC, R_Z)
            new_mode = _next_mode(mode, sc, P, n)
            # ---- period marker: entering mode +1
            if new_mode == 1:
                if tmark > -1e299:
                    tp = te - tmark
                    if ah and tp > 0.0:
                        met[M_HSUM] += 2.0 / tp * math.sqrt(W[R_Z, n + 3] ** 2 + W[R_Z, n + 4] ** 2)
                        met[M_HCNT] += 1.0
                    tprev = tp
                tmark = te
                W[R_Z, n + 3] = 0.0
                W[R_Z, n + 4] = 0.0
                if te >= tmeas:
                    if nup == 0:
                        met[M_TFIRST] = te
                        W[R_Z, n + 1] = 0.0
                        aq = True
                    else:
                        met[M_TLAST] = te
                        met[M_Q] = W[R_Z, n + 1]
                    nup += 1
                ah = harmonic and aq and tprev > 0.0
                acc = (1 if aq else 0) | (2 if ar else 0) | (4 if ah else 0)
            mode = new_mode
            met[M_NEV] += 1.0
            nev += 1
            ta = te
            sig, dsig = _rhs(W, R_Z, R_FA, P, n, ta, _disturbance(P, n, ta), mode, acc, tmark, tprev, -1.0)
            sing_start = zero_event
        if met[M_DIVERGED] != 0.0:
            break
        k = kt
    met[M_NUP] = nup
    met[M_R] = W[R_Z, n + 2]
    met[M_TEND] = t
    for q in range(n):
        X[q] = W[R_Z, q]
    X[npad] = W[R_Z, n]
    modes[0] = mode
    marks[K_TMARK] = tmark
    marks[K_TPREV] = tprev


@njit(cache=True, error_model="numpy", parallel=True)
def run_batch(X, modes, marks, A, Bu, Bf, C, Cu, Du, ctrl, dist, t0, h, nsteps, tmeas, bound,
              rec, rec_every, met, nx, harmonic):
    """Advance every loop of the batch in place, loops spread over the cores (see the module
    docstring).

    Shapes (N loops, n states padded with zeros): ``X (N, n+1)`` = [linear state, v];
    ``modes (N,)`` int64; ``marks (N, 2)`` = [last up-marker time, previous period];
    ``A (N, n, n)``; ``Bu, Bf, C, Cu (N, n)``; ``Du (N,)``; ``ctrl (N, 7)``;
    ``dist (N, 3)`` = [alpha, Omega, phase]; ``t0, h, tmeas (N,)``; ``nsteps (N,)`` int64;
    ``rec (N, R, 4)`` = [t, sigma, u, ubar] every ``rec_every`` steps (0: none);
    ``met (N, 16)`` output metrics; ``nx (N,)`` int64 each loop's own state dimension;
    ``harmonic``: accumulate the first harmonic (two trigonometric calls per stage) or not.
    """
    for i in prange(X.shape[0]):
        _run_one(X[i], modes[i:i + 1], marks[i], A[i], Bu[i], Bf[i], C[i], Cu[i], Du[i], ctrl[i],
                 dist[i], t0[i], h[i], nsteps[i], tmeas[i], bound, rec[i], rec_every, met[i], nx[i], harmonic)


@njit(cache=True, error_model="numpy")
def run_batch_serial(X, modes, marks, A, Bu, Bf, C, Cu, Du, ctrl, dist, t0, h, nsteps, tmeas, bound,
                     rec, rec_every, met, nx, harmonic):
    """:func:`run_batch` on one thread: same per-loop code, so bit-identical results, without the
    thread-pool launch (which costs more than a small batch's work)."""
    for i in range(X.shape[0]):
        _run_one(X[i], modes[i:i + 1], marks[i], A[i], Bu[i], Bf[i], C[i], Cu[i], Du[i], ctrl[i],
                 dist[i], t0[i], h[i], nsteps[i], tmeas[i], bound, rec[i], rec_every, met[i], nx[i], harmonic)

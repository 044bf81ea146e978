r""":func:`~chatter_gym.sim._kernel.careful._careful_step` for 3-state loops (the paper-000 loop,
002's first-order actuator) on scalars (:mod:`~chatter_gym.sim._kernel.stretch3`): the same
control flow and floating-point operations, so the same numbers bit for bit
(``tests/sim/test_sim_scalar_path.py``), with the state rows in registers instead of the work rows
of W (the cost of a switch: ``studies/kernel_convergence/switch_cost.py``). Only rows R_Z and R_FA
of W are read and written, as the scalar fast path
:func:`~chatter_gym.sim._kernel.fast._fast_steps3` does.
"""

from __future__ import annotations

import math

from numba import njit

from .careful import _cubic_curvature, _flag_diverged, _move_stops, _reachable
from .events import _cubic_root, _dip_below, _hermite, _track_extrema
from .layout import (_MAX_EVENTS_PER_STEP, _MAX_NEWTON, ACC_H, ACC_Q, ACC_R, C_B, C_EPS, DIP_RTOL, LONG_STEP, M_HCNT,
                     M_HSUM, M_NEV, M_Q, M_TFIRST, M_TLAST, M_ZENO, MERGE_FRACTION, NEWTON_ATOL,
                     NO_MARK_BELOW, R_FA, R_Z, T_K1, ZERO, FALSE)
from .field import _anchors, _coefficients3, _o_ctrl, _o_dist
from .law import event_fn, next_mode
from .steps import _diverged3
from .stretch3 import _advance3, _dist3, _rhs3


@njit(cache=True, error_model="numpy", inline="always")
def _diverged_row(z, sig, dsig, bound):
    return _diverged3(sig, dsig, z[0], z[1], z[2], z[3], bound[0], bound[1], bound[2], bound[3])


@njit(cache=True, error_model="numpy", inline="always")
def _accept3(met, ar, z, f, sig, dsig, zb, fb, sb, db, H, ta, bound):
    """:func:`~chatter_gym.sim._kernel.careful._accept`: (z, f, sigma, dsigma, diverged)."""
    if _diverged_row(zb, sb, db, bound):
        _flag_diverged(met, ta)
        return z, f, sig, dsig, True
    if ar:
        _track_extrema(met, sig, dsig, sb, db, H)
    return zb, fb, sb, db, False


@njit(cache=True, error_model="numpy", inline="always")
def _leave_frozen_mode3(z, f, mode, sig, dsig, t, acc, tmark, tprev, cf, dist, eps, b):
    """:func:`~chatter_gym.sim._kernel.careful._leave_frozen_mode`: (mode, f, sigma, dsigma)."""
    g2c, g2d = event_fn(mode, sig, eps, b)
    if g2c * sig + g2d <= 0.0:
        mode = next_mode(mode, sig, eps)
        f, sig, dsig = _rhs3(z, t, _dist3(dist, t), mode, acc, tmark, tprev, -1.0, cf)
    return mode, f, sig, dsig


@njit(cache=True, error_model="numpy", inline="always")
def _event_substep3(z, f, ta, tau, h, sig, dsig, me, sing_start, zero_event, mode, acc, tmark, tprev, cf, anc):
    """:func:`~chatter_gym.sim._kernel.careful._event_substep`: (zc, fc, sigma, dsigma, crossed)."""
    if tau <= 0.0:
        return z, f, sig, dsig, False
    nthe = 2 * me if tau > LONG_STEP * h else me
    return _advance3(z, f, ta, tau, me, nthe, sing_start, zero_event, mode, acc, tmark, tprev, cf, anc)


@njit(cache=True, error_model="numpy")
def _locate_event3(z, f, ta, H, h, sig, dsig, ga, gb, cg, dg, db, xhi, me, sing_start, zero_event, mode, acc,
                   tmark, tprev, cf, anc, rtol, smooth):
    """:func:`~chatter_gym.sim._kernel.careful._locate_event`: (tau, zc, sigma, dsigma, g) at the event."""
    c0, c1, c2, c3 = _hermite(ga, cg * dsig, gb, cg * db, H)
    x = 0.0 if ga <= 0.0 else _cubic_root(c0, c1, c2, c3, 0.0, xhi)
    lo, hi = 0.0, xhi * H
    tau = x * H
    zc, sc, dc, gc, valid, xc = z, sig, dsig, ga, True, False
    converged = False
    glo = ga  # g at lo
    for _it in range(_MAX_NEWTON):
        zc, fc, sc, dc, xc = _event_substep3(z, f, ta, tau, h, sig, dsig, me, sing_start, zero_event, mode, acc,
                                             tmark, tprev, cf, anc)
        gc = cg * sc + dg
        valid = _reachable(sig, dsig, sc, dc, tau)
        if gc > 0.0 and valid:
            lo = tau
            glo = gc
        else:
            hi = tau
        slope = cg * dc
        tn = tau - gc / slope if slope != 0.0 else 0.5 * (lo + hi)
        newton = slope != 0.0 and lo <= tn <= hi
        if not newton:
            tn = 0.5 * (lo + hi)
        tol = rtol * H + NEWTON_ATOL * abs(ta)
        d = tn - tau
        if smooth and newton and valid:
            g2 = _cubic_curvature(c2, c3, tau / H, H)
            if _move_stops(d, slope, g2, H, tol):
                zc = (zc[0] + d * fc[0], zc[1] + d * fc[1], zc[2] + d * fc[2], zc[3] + d * fc[3],
                      zc[4] + d * fc[4], zc[5] + d * fc[5], zc[6] + d * fc[6], zc[7] + d * fc[7])
                sc, dc, tau = sc + d * dc, dc + d * cg * g2, tn
                gc = cg * sc + dg
                converged = True
                break
        if abs(d) <= tol:
            converged = True
            break
        tau = tn
    # out of iterations on a sub-step that ran through the zero and ended farther from it than the valid
    # end of the bracket: that state is garbage (docs/simulation.md, "Near tangencies"), take lo
    if not valid or (xc and not converged and abs(gc) > glo):
        tau = lo
        zc, _, sc, dc, _ = _event_substep3(z, f, ta, tau, h, sig, dsig, me, sing_start, zero_event, mode, acc, tmark,
                                           tprev, cf, anc)
        gc = cg * sc + dg
    return tau, zc, sc, dc, gc


@njit(cache=True, error_model="numpy", inline="always")
def _on_up_marker3(z, met, te, tmeas, tmark, tprev, nup, aq, ar, ah, harmonic):
    """:func:`~chatter_gym.sim._kernel.careful._on_up_marker` on row z: (z, tmark, tprev, nup, aq, ah, acc)."""
    if tmark > NO_MARK_BELOW:
        tp = te - tmark
        if ah and tp > 0.0:
            met[M_HSUM] += 2.0 / tp * math.sqrt(z[6] ** 2 + z[7] ** 2)
            met[M_HCNT] += 1.0
        tprev = tp
    tmark = te
    q = z[4]
    if te >= tmeas:
        if nup == 0:
            met[M_TFIRST] = te
            q = 0.0
            aq = True
        else:
            met[M_TLAST] = te
            met[M_Q] = q
        nup += 1
    ah = harmonic and aq and tprev > 0.0
    acc = (ACC_Q if aq else 0) | (ACC_R if ar else 0) | (ACC_H if ah else 0)
    return (z[0], z[1], z[2], z[3], q, z[5], 0.0, 0.0), tmark, tprev, nup, aq, ah, acc


@njit(cache=True, error_model="numpy")
def _careful_step3(W, P, met, k, t0, h, can_merge, sig, dsig, mode, acc, tmark, tprev, nup, aq, ar, ah,
                   sing_start, msub_sing, zero_event, tmeas, bound, harmonic, event_rtol):
    """:func:`~chatter_gym.sim._kernel.careful._careful_step` for n = 3 (same arguments but n, same returns)."""
    cf = _coefficients3(P)
    ok, od = _o_ctrl(3), _o_dist(3)
    eps, b = P[ok + C_EPS], P[ok + C_B]
    dist = (P[od], P[od + 1], P[od + 2])
    anc = _anchors(dist[0], dist[1], dist[2], t0 + k * h, acc, tmark, tprev)
    z = (W[R_Z, 0], W[R_Z, 1], W[R_Z, 2], W[R_Z, 3], W[R_Z, 4], W[R_Z, 5], W[R_Z, 6], W[R_Z, 7])
    f = (W[R_FA, 0], W[R_FA, 1], W[R_FA, 2], W[R_FA, 3], W[R_FA, 4], W[R_FA, 5], W[R_FA, 6], W[R_FA, 7])
    kt = k + 1
    t_target = t0 + kt * h
    ta = t0 + k * h
    nev = 0
    counted, marked = False, False  # see _careful_step
    mk_tmark, mk_tprev, mk_nup, mk_aq, mk_ah, mk_acc = tmark, tprev, nup, aq, ah, acc
    mk_met = (0.0, 0.0, 0.0, 0.0, 0.0)
    mk_acc_rows = (0.0, 0.0, 0.0)
    while True:
        H = t_target - ta
        if H <= 0.0:
            break
        # see _careful_step: merge two grid steps rather than step next to the singularity
        if can_merge and sing_start and H < MERGE_FRACTION * h:
            kt += 1
            t_target = t0 + kt * h
            can_merge = False
            continue
        ms = msub_sing if sing_start else 0
        nth = 2 * ms if H > LONG_STEP * h else ms
        zb, fb, sb, db, crossed = _advance3(z, f, ta, H, ms, nth, sing_start, FALSE, mode, acc, tmark, tprev, cf, anc)
        cg, dg = event_fn(mode, sb, eps, b)
        ga = cg * sig + dg
        gb = cg * sb + dg
        xhi = 1.0
        event = gb <= 0.0 or crossed
        if not event:
            event, xhi = _dip_below(ga, cg * dsig, gb, cg * db, H)
        if not event and can_merge and cg * db < 0.0 and gb < -MERGE_FRACTION * h * cg * db:
            kt += 1
            t_target = t0 + kt * h
            can_merge = False
            continue
        if event and nev >= _MAX_EVENTS_PER_STEP:
            met[M_ZENO] += 1.0  # Zeno-like switching: freeze the mode (see _careful_step)
            event = False
            if ms > 0:
                zb, fb, sb, db, _ = _advance3(z, f, ta, H, ZERO, ZERO, FALSE, FALSE, mode, acc, tmark, tprev, cf, anc)
        if not event:
            z, f, sig, dsig, dv = _accept3(met, ar, z, f, sig, dsig, zb, fb, sb, db, H, ta, bound)
            if dv:
                break
            sing_start = False
            if nev >= _MAX_EVENTS_PER_STEP:
                mode, f, sig, dsig = _leave_frozen_mode3(z, f, mode, sig, dsig, t_target, acc, tmark, tprev, cf,
                                                         dist, eps, b)
            break
        me = msub_sing if (sing_start or zero_event) else 0
        tau, zc, sc, dc, gc = _locate_event3(z, f, ta, H, h, sig, dsig, ga, gb, cg, dg, db, xhi, me, sing_start,
                                             zero_event, mode, acc, tmark, tprev, cf, anc, event_rtol,
                                             me == 0 and (mode == 0 or cf[T_K1] <= 0.0))
        if gb > 0.0 and not crossed and gc > DIP_RTOL * max(ga, gb):  # the cubic's dip was no double crossing
            z, f, sig, dsig, _ = _accept3(met, ar, z, f, sig, dsig, zb, fb, sb, db, H, ta, bound)
            sing_start = False
            break
        if _diverged_row(zc, sc, dc, bound):
            _flag_diverged(met, ta)
            break
        te = ta + tau
        if ar:
            _track_extrema(met, sig, dsig, sc, dc, tau)
        z = zc
        new_mode = next_mode(mode, sc, eps)
        if zero_event and counted and tau == 0.0 and ga <= 0.0:  # a zero-length event: see _careful_step
            met[M_NEV] -= 1.0
            if marked:
                tmark, tprev, nup, aq, ah, acc = mk_tmark, mk_tprev, mk_nup, mk_aq, mk_ah, mk_acc
                met[M_HSUM], met[M_HCNT], met[M_TFIRST], met[M_TLAST], met[M_Q] = mk_met
                z = (z[0], z[1], z[2], z[3], mk_acc_rows[2], z[5], mk_acc_rows[0], mk_acc_rows[1])
            counted, marked = False, False
        else:
            marked = new_mode == 1
            if marked:  # the period marker
                mk_tmark, mk_tprev, mk_nup, mk_aq, mk_ah, mk_acc = tmark, tprev, nup, aq, ah, acc
                mk_met = (met[M_HSUM], met[M_HCNT], met[M_TFIRST], met[M_TLAST], met[M_Q])
                mk_acc_rows = (z[6], z[7], z[4])
                z, tmark, tprev, nup, aq, ah, acc = _on_up_marker3(z, met, te, tmeas, tmark, tprev, nup, aq, ar, ah,
                                                                   harmonic)
            met[M_NEV] += 1.0
            counted = True
        mode = new_mode
        nev += 1
        ta = te
        anc = _anchors(dist[0], dist[1], dist[2], ta, acc, tmark, tprev)
        f, sig, dsig = _rhs3(z, ta, anc[0][0], mode, acc, tmark, tprev, -1.0, cf, (anc[1][0], anc[1][1]))
        sing_start = zero_event
    for q in range(8):
        W[R_Z, q] = z[q]
        W[R_FA, q] = f[q]
    return kt, sig, dsig, mode, acc, tmark, tprev, nup, aq, ah, sing_start

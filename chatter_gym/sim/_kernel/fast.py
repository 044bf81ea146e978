"""The hot loop: plain RK4 grid steps while nothing needs care, generic and for 3-state loops (the
same floating-point operations on scalars, :func:`~chatter_gym.sim._kernel.field._field3`)."""

from __future__ import annotations

import math

from numba import njit

from .events import _dip_below, _track_extrema
from .field import _acc_rates, _coefficients3, _field3, _o_ctrl, _o_dist, _rhs, _sigma, _sigma3
from .layout import (_RESYNC, _TWO_PI, ACC_H, C_B, C_EPS, R_FA, R_FB, R_Z, R_ZB, STATUS_CAREFUL, STATUS_DIVERGED, STATUS_REACHED)
from .steps import _diverged, _diverged3, _rk4


@njit(cache=True, error_model="numpy", inline="always")
def _step_constants(P, n, h):
    """What both fast paths read once per call: the layer eps, the hysteresis b, the disturbance
    (alpha, Omega, phase) and (sin, cos) of Omega h/2 for its rotation."""
    ok = _o_ctrl(n)
    od = _o_dist(n)
    Om = P[od + 1]
    return P[ok + C_EPS], P[ok + C_B], P[od], Om, P[od + 2], math.sin(0.5 * Om * h), math.cos(0.5 * Om * h)


@njit(cache=True, error_model="numpy", inline="always")
def _half_steps(s, co, sh, ch):
    """(sin, cos) of a phase rotated by half a step, then by another (sh, ch: of the half step)."""
    s_h = s * ch + co * sh
    c_h = co * ch - s * sh
    s_1 = s_h * ch + c_h * sh
    c_1 = c_h * ch - s_h * sh
    return s_h, c_h, s_1, c_1


@njit(cache=True, error_model="numpy", inline="always")
def _disturbance_stages(s, co, sync, ta, alpha, Om, ph, sh, ch):
    """F at t + h/2 and t + h from (sin, cos) of the disturbance phase at t, rotated by half a step
    twice (sh, ch = sin, cos of Omega h/2); the phase is recomputed directly when ``sync`` reaches
    0, every _RESYNC steps. Returns (F(t + h/2), F(t + h), sin and cos at t + h, sync)."""
    if alpha == 0.0:
        return 0.0, 0.0, s, co, sync
    if sync == 0:
        s = math.sin(Om * ta + ph)
        co = math.cos(Om * ta + ph)
        sync = _RESYNC
    s_h, _, s_1, c_1 = _half_steps(s, co, sh, ch)
    return alpha * s_h, alpha * s_1, s_1, c_1, sync - 1


@njit(cache=True, error_model="numpy", inline="always")
def _harmonic_half_step(acc, h, tprev):
    """(sin, cos) of the first harmonic's phase advance over half a step (2 pi (h/2) / tprev), for
    :func:`_harmonic_stages`; (0, 1) when the harmonic is not accumulated (tprev is then no period)."""
    if not (acc & ACC_H):
        return 0.0, 1.0
    w = _TWO_PI * (0.5 * h) / tprev
    return math.sin(w), math.cos(w)


@njit(cache=True, error_model="numpy", inline="always")
def _harmonic_stages(hs, hc, hsync, ta, acc, tmark, tprev, hsh, hch):
    """The first harmonic's (sin, cos) at t + h/2 and at t + h (phase 2 pi (t - tmark) / tprev) from
    those at t, rotated as the disturbance's (:func:`_disturbance_stages`, every _RESYNC steps
    recomputed directly): a plain step then costs no trigonometric call for the harmonic either.
    Returns ((sin, cos) at t + h/2, (sin, cos) at t + h, hsync)."""
    if not (acc & ACC_H):
        return (0.0, 1.0), (0.0, 1.0), hsync
    if hsync == 0:
        phi = _TWO_PI * (ta - tmark) / tprev
        hs = math.sin(phi)
        hc = math.cos(phi)
        hsync = _RESYNC
    s_h, c_h, s_1, c_1 = _half_steps(hs, hc, hsh, hch)
    return (s_h, c_h), (s_1, c_1), hsync - 1


@njit(cache=True, error_model="numpy", inline="always")
def _needs_care(mode, sig, dsig, sb, db, eps, bh, h, look):
    """True if the plain step (sig, dsig) -> (sb, db) must go to the general handler: the event
    function of the mode reached 0, may have dipped below 0 inside the step, or (``look``) is due
    within h/2 after it."""
    if eps > 0.0:
        if mode == 0:
            cg = -1.0 if sb >= 0.0 else 1.0
            dg = eps
        else:
            cg = float(mode)
            dg = -eps
    else:
        cg = float(mode)
        dg = bh
    gb = cg * sb + dg
    if gb <= 0.0:
        return True
    if cg * dsig < 0.0 and cg * db > 0.0:
        dip, _ = _dip_below(cg * sig + dg, cg * dsig, gb, cg * db, h)
        if dip:
            return True
    return look and cg * db < 0.0 and gb < -0.5 * h * cg * db


@njit(cache=True, error_model="numpy")
def _fast_steps(W, P, n, k, k_stop, t0, h, mode, acc, tmark, tprev, met, ar, bound, look):
    """Plain RK4 grid steps from k while nothing needs care: the hot loop, kept free of calls.

    The disturbance and the first harmonic's phase at the stage times come from rotations of
    (sin, cos) of their phases, recomputed directly every _RESYNC steps. Returns (k, sigma, dsigma, status): STATUS_REACHED
    k_stop; STATUS_CAREFUL: the step from k needs the careful handler (state left at step k);
    STATUS_DIVERGED: the step from k diverged."""
    nz = W.shape[1]
    m = nz if acc != 0 else n + 1
    eps, bh, alpha, Om, ph, sh, ch = _step_constants(P, n, h)
    sig = _sigma(W, R_Z, P, n)
    dsig = _sigma(W, R_FA, P, n)
    s = 0.0
    co = 1.0
    sync = 0
    hsh, hch = _harmonic_half_step(acc, h, tprev)
    hph, hp1 = (0.0, 1.0), (0.0, 1.0)
    hsync = 0
    for kk in range(k, k_stop):
        ta = t0 + kk * h
        Fh, F1, s, co, sync = _disturbance_stages(s, co, sync, ta, alpha, Om, ph, sh, ch)
        hph, hp1, hsync = _harmonic_stages(hp1[0], hp1[1], hsync, ta, acc, tmark, tprev, hsh, hch)
        _rk4(W, R_Z, R_FA, R_ZB, ta, h, Fh, F1, P, n, mode, acc, tmark, tprev, hph, hp1)
        sb, db = _rhs(W, R_ZB, R_FB, P, n, ta + h, F1, mode, acc, tmark, tprev, -1.0, hp1)
        if _needs_care(mode, sig, dsig, sb, db, eps, bh, h, look):
            return kk, sig, dsig, STATUS_CAREFUL
        if _diverged(W, R_ZB, n, bound, sb, db):
            return kk, sig, dsig, STATUS_DIVERGED
        if ar:
            _track_extrema(met, sig, dsig, sb, db, h)
        for q in range(m):
            W[R_Z, q] = W[R_ZB, q]
            W[R_FA, q] = W[R_FB, q]
        sig = sb
        dsig = db
    return k_stop, sig, dsig, STATUS_REACHED


@njit(cache=True, error_model="numpy")
def _fast_steps3(W, P, k, k_stop, t0, h, mode, acc, tmark, tprev, met, ar, bound, look):
    """:func:`_fast_steps` for 3-state loops (the paper-000 loop, 002's first-order actuator),
    the same arithmetic on scalars. Leaves the state and f(state) in rows R_Z, R_FA."""
    cf = _coefficients3(P)
    eps, bh, alpha, Om, ph, sh, ch = _step_constants(P, 3, h)
    lim0, lim1, lim2, limv = bound[0], bound[1], bound[2], bound[3]
    x0, x1, x2, v = W[R_Z, 0], W[R_Z, 1], W[R_Z, 2], W[R_Z, 3]
    aQ, aR, aS, aC = W[R_Z, 4], W[R_Z, 5], W[R_Z, 6], W[R_Z, 7]
    d0, d1, d2, dv = W[R_FA, 0], W[R_FA, 1], W[R_FA, 2], W[R_FA, 3]
    rq, rr, rs, rc = W[R_FA, 4], W[R_FA, 5], W[R_FA, 6], W[R_FA, 7]
    sig = _sigma3(x0, x1, x2, cf)
    dsig = _sigma3(d0, d1, d2, cf)
    s = 0.0
    co = 1.0
    sync = 0
    hsh, hch = _harmonic_half_step(acc, h, tprev)
    hph, hp1 = (0.0, 1.0), (0.0, 1.0)
    hsync = 0
    status = STATUS_REACHED
    kk = k
    h2 = 0.5 * h
    h6 = h / 6.0
    while kk < k_stop:
        ta = t0 + kk * h
        # (sin, cos) advance before the step is accepted: a rejected step returns, and the next
        # call recomputes the phase directly
        Fh, F1, s, co, sync = _disturbance_stages(s, co, sync, ta, alpha, Om, ph, sh, ch)
        hph, hp1, hsync = _harmonic_stages(hp1[0], hp1[1], hsync, ta, acc, tmark, tprev, hsh, hch)
        e0, e1, e2, ev, sg2, ds2 = _field3(x0 + h2 * d0, x1 + h2 * d1, x2 + h2 * d2, v + h2 * dv, Fh, mode, -1.0, cf)
        g0, g1, g2, gv, sg3, ds3 = _field3(x0 + h2 * e0, x1 + h2 * e1, x2 + h2 * e2, v + h2 * ev, Fh, mode, -1.0, cf)
        p0, p1, p2, pv, sg4, ds4 = _field3(x0 + h * g0, x1 + h * g1, x2 + h * g2, v + h * gv, F1, mode, -1.0, cf)
        y0 = x0 + h6 * (d0 + 2.0 * e0 + 2.0 * g0 + p0)
        y1 = x1 + h6 * (d1 + 2.0 * e1 + 2.0 * g1 + p1)
        y2 = x2 + h6 * (d2 + 2.0 * e2 + 2.0 * g2 + p2)
        yv = v + h6 * (dv + 2.0 * ev + 2.0 * gv + pv)
        b0, b1, b2, bv, sb, db = _field3(y0, y1, y2, yv, F1, mode, -1.0, cf)
        if _needs_care(mode, sig, dsig, sb, db, eps, bh, h, look):
            status = STATUS_CAREFUL
            break
        if _diverged3(sb, db, y0, y1, y2, yv, lim0, lim1, lim2, limv):
            status = STATUS_DIVERGED
            break
        if acc != 0:
            q2, r2, s2, c2 = _acc_rates(sg2, ds2, ta + h2, acc, tmark, tprev, hph)
            q3, r3, s3, c3 = _acc_rates(sg3, ds3, ta + h2, acc, tmark, tprev, hph)
            q4, r4, s4, c4 = _acc_rates(sg4, ds4, ta + h, acc, tmark, tprev, hp1)
            aQ += h6 * (rq + 2.0 * q2 + 2.0 * q3 + q4)
            aR += h6 * (rr + 2.0 * r2 + 2.0 * r3 + r4)
            aS += h6 * (rs + 2.0 * s2 + 2.0 * s3 + s4)
            aC += h6 * (rc + 2.0 * c2 + 2.0 * c3 + c4)
            rq, rr, rs, rc = _acc_rates(sb, db, ta + h, acc, tmark, tprev, hp1)
        if ar:
            _track_extrema(met, sig, dsig, sb, db, h)
        x0, x1, x2, v = y0, y1, y2, yv
        d0, d1, d2, dv = b0, b1, b2, bv
        sig = sb
        dsig = db
        kk += 1
    W[R_Z, 0], W[R_Z, 1], W[R_Z, 2], W[R_Z, 3] = x0, x1, x2, v
    W[R_Z, 4], W[R_Z, 5], W[R_Z, 6], W[R_Z, 7] = aQ, aR, aS, aC
    W[R_FA, 0], W[R_FA, 1], W[R_FA, 2], W[R_FA, 3] = d0, d1, d2, dv
    W[R_FA, 4], W[R_FA, 5], W[R_FA, 6], W[R_FA, 7] = rq, rr, rs, rc
    return kk, sig, dsig, status

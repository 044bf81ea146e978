r"""The careful step: one grid step (or two merged) with every event inside it located to machine
precision, for the steps the fast paths hand over (see :mod:`chatter_gym.sim._kernel.driver`).

Within a mode the vector field is smooth; a mode changes only at an event, the zero of the affine
event function :math:`g(\sigma)` of the mode. The step is cut at each event: a Hermite-cubic first
guess, then safeguarded Newton iterations on the re-integrated sub-step (:func:`_locate_event`).
A trial sub-step through an event is no state of the loop: only accepted states and located
events are tested for divergence, and a Zeno freeze never accepts a stretched trial (F7; see
docs/simulation.md, "Real sliding").

Every sub-step of the step starts at ta (its start, then each located event), and all of them
take the disturbance and the first harmonic's phase at their stages by rotating their phasors at
ta (:func:`~chatter_gym.sim._kernel.field._anchors`, anchored again after each event): the
re-integrations of Newton cost no trigonometric call of their own.
"""

from __future__ import annotations

import math

from numba import njit

from .events import _cubic_root, _dip_below, _event_fn, _hermite, _next_mode, _track_extrema
from .field import _anchors, _disturbance, _o_ctrl, _o_dist, _rhs_at
from .layout import (_MAX_EVENTS_PER_STEP, _MAX_NEWTON, ACC_H, ACC_Q, ACC_R, C_K1, DIP_RTOL, E_C, E_Q, E_S,
                     LONG_STEP, M_DIVERGED, M_HCNT, M_HSUM, M_NEV, M_Q, M_TDIV, M_TFIRST, M_TLAST, M_ZENO, MERGE_FRACTION,
                     MOVE_MAX, N_EXTRA, NEWTON_ATOL, NO_MARK_BELOW, R_FA, R_FB, R_FC, R_Z, R_ZB, R_ZC, ZERO, FALSE)
from .steps import _copy_row, _diverged
from .stretch import _advance


@njit(cache=True, error_model="numpy", inline="always")
def _flag_diverged(met, t):
    met[M_DIVERGED] = 1.0
    met[M_TDIV] = t


@njit(cache=True, error_model="numpy", inline="always")
def _accept(W, met, ar, sig, dsig, sb, db, H, ta, n, bound):
    """Accept the sub-step from ta of length H just integrated into rows R_ZB, R_FB (extrema
    tracked inside the window) unless it diverged; returns (sigma, dsigma, diverged).

    Only states that are accepted (and located events) are tested for divergence: a trial step
    through an event is no state of the loop (F7: sigma = 1e18 one step after sigma ~ 1e-51)."""
    if _diverged(W, R_ZB, n, bound, sb, db):
        _flag_diverged(met, ta)
        return sig, dsig, True
    if ar:
        _track_extrema(met, sig, dsig, sb, db, H)
    _copy_row(W, R_ZB, R_Z)
    _copy_row(W, R_FB, R_FA)
    return sb, db, False


@njit(cache=True, error_model="numpy")
def _locate_event(W, P, n, ta, H, h, sig, dsig, ga, gb, cg, dg, db, xhi, me, sing_start, zero_event,
                  mode, acc, tmark, tprev, anc, rtol, smooth):
    """The event time ta + tau in (0, xhi H]: Hermite-cubic guess, then Newton on g of the
    re-integrated sub-step, kept in the bracket. Leaves the state at the event in rows R_ZC, R_FC;
    returns (tau, sigma, dsigma, g) there.

    An iterate farther from the start than its sub-step's rates can carry it is no state and counts
    as past the zero (F7, where a stretched sub-step through the next zero of sigma gave sigma = -4e7
    after 8e-9 s from sigma ~ 1e-48 at a rate of 5e-3); if the last iterate is one, the event is taken
    at the end of the bracket on the valid side. (w leaving its range is no test here: w reaches 0 at
    the end of these sub-steps, and for large m it does inside at a rounding past the zero; it is a test
    only when Newton ran out of iterations on such a sub-step: docs/simulation.md, "Near tangencies".)

    Where the mode's field is ``smooth`` (no |sigma|^rho term), Newton's last update is a move
    of the sub-step's end along its rate instead of one more re-integration (:func:`_move_stops`)."""
    c0, c1, c2, c3 = _hermite(ga, cg * dsig, gb, cg * db, H)
    x = 0.0 if ga <= 0.0 else _cubic_root(c0, c1, c2, c3, 0.0, xhi)
    lo, hi = 0.0, xhi * H
    tau = x * H
    sc, dc, gc, valid, xc = sig, dsig, ga, True, False
    converged = False
    glo = ga  # g at lo
    for _it in range(_MAX_NEWTON):
        sc, dc, xc = _event_substep(W, P, n, ta, tau, h, sig, dsig, me, sing_start, zero_event, mode, acc, tmark, tprev, anc)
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
                for q in range(n + N_EXTRA):
                    W[R_ZC, q] = W[R_ZC, q] + d * W[R_FC, q]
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
        sc, dc, _ = _event_substep(W, P, n, ta, tau, h, sig, dsig, me, sing_start, zero_event, mode, acc, tmark, tprev, anc)
        gc = cg * sc + dg
    return tau, sc, dc, gc


@njit(cache=True, error_model="numpy", inline="always")
def _cubic_curvature(c2, c3, x, H):
    """g'' at x of the Hermite cubic p(x) = c0 + c1 x + c2 x^2 + c3 x^3 of the step of length H."""
    return (2.0 * c2 + 6.0 * c3 * x) / (H * H)


@njit(cache=True, error_model="numpy", inline="always")
def _move_stops(d, slope, g2, H, tol):
    r"""Whether Newton's update d of the event time may be a move along the rate, with no further
    re-integration, in a mode whose field is smooth.

    The moved end misses the zero of g by :math:`\tfrac12 g'' d^2`, i.e. the time by
    :math:`\tfrac12 |g''| d^2 / |g'|`: the move stops where that is within Newton's own tolerance
    ``tol``. The curvature g'' is the Hermite cubic's (accurate to O(H^2) in a smooth mode); at an
    inflection, where it vanishes, the cubic term bounds the miss instead, which the cap
    ``|d| <= MOVE_MAX H`` keeps below 1e-14 H at 32 steps per period (docs/simulation.md, "A move
    along the rate")."""
    return abs(d) <= MOVE_MAX * H and 0.5 * abs(g2) * d * d <= abs(slope) * tol


@njit(cache=True, error_model="numpy", inline="always")
def _reachable(sa, da, sb, db, tau):
    """sigma can go from sa to sb in a sub-step of length tau with rates da, db at its ends (with a
    factor 2 to spare: sigma's rate is smooth on a sub-step of at most a grid step)."""
    return math.isfinite(sb) and math.isfinite(db) and abs(sb - sa) <= 2.0 * (abs(da) + abs(db)) * tau


@njit(cache=True, error_model="numpy", inline="always")
def _event_substep(W, P, n, ta, tau, h, sig, dsig, me, sing_start, zero_event, mode, acc, tmark, tprev, anc):
    """The sub-step of length tau from the step's start (rows R_Z, R_FA) to a trial event time,
    into rows R_ZC, R_FC; returns (sigma, dsigma) there and whether it ran through a zero of sigma."""
    if tau <= 0.0:
        _copy_row(W, R_Z, R_ZC)
        _copy_row(W, R_FA, R_FC)
        return sig, dsig, False
    nthe = 2 * me if tau > LONG_STEP * h else me
    sc, dc, xc = _advance(W, R_Z, R_FA, R_ZC, R_FC, ta, tau, me, nthe, sing_start, zero_event, P, n, mode, acc,
                         tmark, tprev, anc)
    return sc, dc, xc


@njit(cache=True, error_model="numpy", inline="always")
def _on_up_marker(W, met, n, te, tmeas, tmark, tprev, nup, aq, ar, ah, harmonic):
    """The event at te enters mode +1: a period ends (first harmonic of the one before, Q over
    whole periods). Returns the new (tmark, tprev, nup, aq, ah, acc)."""
    if tmark > NO_MARK_BELOW:
        tp = te - tmark
        if ah and tp > 0.0:
            met[M_HSUM] += 2.0 / tp * math.sqrt(W[R_Z, n + E_S] ** 2 + W[R_Z, n + E_C] ** 2)
            met[M_HCNT] += 1.0
        tprev = tp
    tmark = te
    W[R_Z, n + E_S] = 0.0
    W[R_Z, n + E_C] = 0.0
    if te >= tmeas:
        if nup == 0:
            met[M_TFIRST] = te
            W[R_Z, n + E_Q] = 0.0
            aq = True
        else:
            met[M_TLAST] = te
            met[M_Q] = W[R_Z, n + E_Q]
        nup += 1
    ah = harmonic and aq and tprev > 0.0
    acc = (ACC_Q if aq else 0) | (ACC_R if ar else 0) | (ACC_H if ah else 0)
    return tmark, tprev, nup, aq, ah, acc


@njit(cache=True, error_model="numpy", inline="always")
def _leave_frozen_mode(W, P, n, mode, sig, dsig, t, acc, tmark, tprev):
    """After a Zeno-like stretch with the mode frozen: the mode that sigma's side calls for."""
    g2c, g2d = _event_fn(mode, sig, P, n)
    if g2c * sig + g2d <= 0.0:
        mode = _next_mode(mode, sig, P, n)
        sig, dsig = _rhs_at(W, R_Z, R_FA, P, n, t, _disturbance(P, n, t), mode, acc, tmark, tprev, -1.0)
    return mode, sig, dsig


@njit(cache=True, error_model="numpy")
def _careful_step(W, P, n, met, k, t0, h, can_merge, sig, dsig, mode, acc, tmark, tprev, nup, aq, ar, ah,
                  sing_start, msub_sing, zero_event, tmeas, bound, harmonic, event_rtol):
    """Grid step k -> k + 1 (k + 2 when merged) cut at every event. Returns (k_end, sigma, dsigma,
    mode, acc, tmark, tprev, nup, aq, ah, sing_start); a divergence is flagged in ``met``.

    Inlined into the driver, as its helpers are: the compiled code is then the single per-loop
    function it was before the split (measured: a call here cost ~10% of an env step)."""
    kt = k + 1
    t_target = t0 + kt * h
    ta = t0 + k * h
    od = _o_dist(n)
    anc = _anchors(P[od], P[od + 1], P[od + 2], ta, acc, tmark, tprev)
    nev = 0
    # whether the last event stands (counted) and entered +1 (marked), and what its marker changed: undone if
    # the next event is zero-length (see below)
    counted, marked = False, False
    mk_tmark, mk_tprev, mk_nup, mk_aq, mk_ah, mk_acc = tmark, tprev, nup, aq, ah, acc
    mk_met = (0.0, 0.0, 0.0, 0.0, 0.0)
    mk_acc_rows = (0.0, 0.0, 0.0)
    while True:
        H = t_target - ta
        if H <= 0.0:
            break
        # Near an event with the |sigma|^rho term, a grid point closer to the event than h/2 would
        # put a regular RK4 step next to the singularity; merge two grid steps instead.
        if can_merge and sing_start and H < MERGE_FRACTION * h:
            kt += 1
            t_target = t0 + kt * h
            can_merge = False
            continue
        ms = msub_sing if sing_start else 0
        nth = 2 * ms if H > LONG_STEP * h else ms
        sb, db, crossed = _advance(W, R_Z, R_FA, R_ZB, R_FB, ta, H, ms, nth, sing_start, FALSE, P, n, mode,
                                   acc, tmark, tprev, anc)
        cg, dg = _event_fn(mode, sb, P, n)
        ga = cg * sig + dg
        gb = cg * sb + dg
        xhi = 1.0
        event = gb <= 0.0 or crossed
        if not event:  # g dips and recovers inside the step: a double crossing, seen on the cubic
            event, xhi = _dip_below(ga, cg * dsig, gb, cg * db, H)
        if not event and can_merge and cg * db < 0.0 and gb < -MERGE_FRACTION * h * cg * db:
            kt += 1  # an event is due within h/2 after this grid point: take it inside a merged step
            t_target = t0 + kt * h
            can_merge = False
            continue
        if event and nev >= _MAX_EVENTS_PER_STEP:
            met[M_ZENO] += 1.0  # Zeno-like switching (a real sliding mode): freeze the mode
            event = False
            if ms > 0:  # the stretched trial ran through the zero (garbage past it): the frozen mode's own step
                sb, db, _ = _advance(W, R_Z, R_FA, R_ZB, R_FB, ta, H, ZERO, ZERO, FALSE, FALSE, P, n, mode, acc,
                                     tmark, tprev, anc)
        if not event:
            sig, dsig, dv = _accept(W, met, ar, sig, dsig, sb, db, H, ta, n, bound)
            if dv:
                break
            sing_start = False
            if nev >= _MAX_EVENTS_PER_STEP:
                mode, sig, dsig = _leave_frozen_mode(W, P, n, mode, sig, dsig, t_target, acc, tmark, tprev)
            break
        me = msub_sing if (sing_start or zero_event) else 0
        tau, sc, dc, gc = _locate_event(W, P, n, ta, H, h, sig, dsig, ga, gb, cg, dg, db, xhi, me, sing_start,
                                        zero_event, mode, acc, tmark, tprev, anc, event_rtol,
                                        me == 0 and (mode == 0 or P[_o_ctrl(n) + C_K1] <= 0.0))
        if gb > 0.0 and not crossed and gc > DIP_RTOL * max(ga, gb):  # the cubic's dip was no real double crossing
            sig, dsig, _ = _accept(W, met, ar, sig, dsig, sb, db, H, ta, n, bound)
            sing_start = False
            break
        if _diverged(W, R_ZC, n, bound, sc, dc):
            _flag_diverged(met, ta)
            break
        te = ta + tau
        if ar:
            _track_extrema(met, sig, dsig, sc, dc, tau)
        _copy_row(W, R_ZC, R_Z)
        new_mode = _next_mode(mode, sc, P, n)
        # a zero at the start of a sub-step that starts on the old side of the event function, just after an
        # event that stands: the mode before that event returns with no time in between, so neither was a
        # crossing (after a cancelled pair, at sigma = 0.0 exactly, the next zero-length event stands again)
        if zero_event and counted and tau == 0.0 and ga <= 0.0:
            met[M_NEV] -= 1.0
            if marked:  # the cancelled event's period marker is undone
                tmark, tprev, nup, aq, ah, acc = mk_tmark, mk_tprev, mk_nup, mk_aq, mk_ah, mk_acc
                met[M_HSUM], met[M_HCNT], met[M_TFIRST], met[M_TLAST], met[M_Q] = mk_met
                W[R_Z, n + E_S], W[R_Z, n + E_C], W[R_Z, n + E_Q] = mk_acc_rows
            counted, marked = False, False
        else:
            marked = new_mode == 1
            if marked:  # the period marker (what it changes kept, for a zero-length event next)
                mk_tmark, mk_tprev, mk_nup, mk_aq, mk_ah, mk_acc = tmark, tprev, nup, aq, ah, acc
                mk_met = (met[M_HSUM], met[M_HCNT], met[M_TFIRST], met[M_TLAST], met[M_Q])
                mk_acc_rows = (W[R_Z, n + E_S], W[R_Z, n + E_C], W[R_Z, n + E_Q])
                tmark, tprev, nup, aq, ah, acc = _on_up_marker(W, met, n, te, tmeas, tmark, tprev, nup, aq, ar, ah,
                                                               harmonic)
            met[M_NEV] += 1.0
            counted = True
        mode = new_mode
        nev += 1
        ta = te
        anc = _anchors(P[od], P[od + 1], P[od + 2], ta, acc, tmark, tprev)
        sig, dsig = _rhs_at(W, R_Z, R_FA, P, n, ta, anc[0][0], mode, acc, tmark, tprev, -1.0, (anc[1][0], anc[1][1]))
        sing_start = zero_event
    return kt, sig, dsig, mode, acc, tmark, tprev, nup, aq, ah, sing_start

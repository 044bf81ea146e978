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

# columns of the controller parameter array
C_M, C_K1, C_K2, C_RHO, C_B, C_EPS, C_MSUB = range(7)
N_CTRL = 7
# columns of the metrics array
(M_NUP, M_TFIRST, M_TLAST, M_Q, M_SUP, M_MAX, M_MIN, M_HSUM, M_HCNT, M_R, M_TR0, M_NEV,
 M_ZENO, M_DIVERGED, M_TDIV, M_TEND) = range(16)
N_METRICS = 16
# columns of the marker memory (persists across calls, as the state does)
K_TMARK, K_TPREV = 0, 1

# Rows of the per-loop work array W (one 2-D array instead of many 1-D ones: every array passed
# to or bound in a jitted function costs reference counting, which dominated the step time).
R_Z, R_FA, R_ZB, R_FB, R_K2, R_K3, R_K4, R_TMP, R_K1, R_Y, R_ZC, R_FC = range(12)
N_ROWS = 12
# components of a state row beyond the linear state X (n) : v, Q, R, S, Cc
N_EXTRA = 5

_MAX_EVENTS_PER_STEP = 24
_MAX_NEWTON = 12
_RESYNC = 64  # fast path: recompute the disturbance phase directly every _RESYNC steps
_TWO_PI = 2.0 * math.pi


# ---------------------------------------------------------------- parameter vector P of one loop
# P = [A (n*n, row-major), Bu (n), Bf (n), C (n), Cu (n), Du, ctrl (7), dist (3)]

@njit(cache=True, error_model="numpy")
def _ok(n):
    """Offset of ctrl in P."""
    return n * n + 4 * n + 1


@njit(cache=True, error_model="numpy")
def pack_parameters(A, Bu, Bf, C, Cu, Du, ctrl, dist, P, n):
    """P of a loop whose first n states are real (the rest is the batch's zero padding)."""
    for r in range(n):
        for c in range(n):
            P[r * n + c] = A[r, c]
    o = n * n
    for r in range(n):
        P[o + r] = Bu[r]
        P[o + n + r] = Bf[r]
        P[o + 2 * n + r] = C[r]
        P[o + 3 * n + r] = Cu[r]
    P[o + 4 * n] = Du
    ok = _ok(n)
    for j in range(N_CTRL):
        P[ok + j] = ctrl[j]
    for j in range(3):
        P[ok + N_CTRL + j] = dist[j]


@njit(cache=True, error_model="numpy")
def _disturbance(P, n, t):
    od = _ok(n) + N_CTRL
    a = P[od]
    return a * math.sin(P[od + 1] * t + P[od + 2]) if a != 0.0 else 0.0


@njit(cache=True, error_model="numpy")
def _sigma(W, zr, P, n):
    oc = n * n + 2 * n
    s = 0.0
    for c in range(n):
        s += P[oc + c] * W[zr, c]
    return s


@njit(cache=True, error_model="numpy", inline="always")
def _rhs(W, zr, dr, P, n, t, F, mode, acc, tmark, tprev, qv):
    """Right-hand side of row ``zr`` into row ``dr`` in mode ``mode`` with disturbance value ``F``;
    returns (sigma, dsigma/dt). A state row is [X (n), v, Q, R, S, Cc].

    ``qv >= 0`` is the value of :math:`|\\sigma|^\\rho` to use (carried as its own variable in stretched
    sub-steps, where computing it from the stage state would be ill-conditioned); ``qv < 0``: from
    the state. ``acc`` is the bit mask of active accumulators: 1 Q, 2 R, 4 harmonic.
    """
    ob = n * n
    of = ob + n
    oc = of + n
    ok = _ok(n)
    sig = 0.0
    for c in range(n):
        sig += P[oc + c] * W[zr, c]
    M = P[ok + C_M]
    k1 = P[ok + C_K1]
    u = W[zr, n]
    if M > 0.0:
        if mode == 0:
            u -= M * sig / P[ok + C_EPS]
        else:
            u -= M * mode
    if k1 > 0.0 and mode != 0:
        if qv >= 0.0:
            u -= k1 * mode * qv
        else:
            a = mode * sig
            if a > 0.0:  # beyond the switching point the frozen-mode term is continued by 0
                rho = P[ok + C_RHO]
                u -= k1 * mode * (math.sqrt(a) if rho == 0.5 else a ** rho)
    dsig = 0.0
    for r in range(n):
        xd = P[ob + r] * u + P[of + r] * F
        for c in range(n):
            xd += P[r * n + c] * W[zr, c]
        W[dr, r] = xd
        dsig += P[oc + r] * xd
    W[dr, n] = -P[ok + C_K2] * mode
    if acc != 0:
        d2 = dsig * dsig
        W[dr, n + 1] = d2 if (acc & 1) else 0.0
        W[dr, n + 2] = d2 if (acc & 2) else 0.0
        if acc & 4:
            phi = _TWO_PI * (t - tmark) / tprev
            W[dr, n + 3] = sig * math.sin(phi)
            W[dr, n + 4] = sig * math.cos(phi)
        else:
            W[dr, n + 3] = 0.0
            W[dr, n + 4] = 0.0
    return sig, dsig


@njit(cache=True, error_model="numpy", inline="always")
def _rk4(W, za, fa, zb, ta, H, Fh, F1, P, n, mode, acc, tmark, tprev):
    """Classical RK4 step from row za (with f(za) in row fa) into row zb; only the components in
    use are integrated (the accumulators are idle outside the measurement window)."""
    nz = W.shape[1]
    m = nz if acc != 0 else n + 1
    h2 = 0.5 * H
    for q in range(m):
        W[R_TMP, q] = W[za, q] + h2 * W[fa, q]
    _rhs(W, R_TMP, R_K2, P, n, ta + h2, Fh, mode, acc, tmark, tprev, -1.0)
    for q in range(m):
        W[R_TMP, q] = W[za, q] + h2 * W[R_K2, q]
    _rhs(W, R_TMP, R_K3, P, n, ta + h2, Fh, mode, acc, tmark, tprev, -1.0)
    for q in range(m):
        W[R_TMP, q] = W[za, q] + H * W[R_K3, q]
    _rhs(W, R_TMP, R_K4, P, n, ta + H, F1, mode, acc, tmark, tprev, -1.0)
    h6 = H / 6.0
    for q in range(m):
        W[zb, q] = W[za, q] + h6 * (W[fa, q] + 2.0 * W[R_K2, q] + 2.0 * W[R_K3, q] + W[R_K4, q])
    for q in range(m, nz):
        W[zb, q] = W[za, q]


@njit(cache=True, error_model="numpy")
def _ibeta_mm(x, m):
    """Regularised incomplete beta I_x(m, m) and its derivative (a polynomial of degree 2m-1)."""
    n = 2 * m - 1
    val = 0.0
    c = 1.0  # binomial C(n, j), built up incrementally
    for j in range(0, n + 1):
        if j >= m:
            val += c * x ** j * (1.0 - x) ** (n - j)
        c = c * (n - j) / (j + 1)
    # derivative x^(m-1) (1-x)^(m-1) / B(m, m), with B(m, m) = ((m-1)!)^2 / (2m-1)!
    der = x ** (m - 1) * (1.0 - x) ** (m - 1) / _beta_mm(m)
    return val, der


@njit(cache=True, error_model="numpy")
def _beta_mm(m):
    b = 1.0
    for j in range(m, 2 * m):
        b /= j
    for j in range(1, m):
        b *= j
    return b


@njit(cache=True, error_model="numpy")
def _stretch(x, m, s0, s1):
    """Map theta -> (t - ta)/H and its derivative: theta^m if only the start is an event,
    1 - (1-theta)^m if only the end is, I_theta(m, m) if both are. With t - t_event ~ theta^m
    the solution is a power series in theta (in (t - t_event)^(1/m))."""
    if s0 and s1:
        return _ibeta_mm(x, m)
    if s0:
        p = _ipow(x, m - 1)
        return p * x, m * p
    p = _ipow(1.0 - x, m - 1)
    return 1.0 - p * (1.0 - x), m * p


@njit(cache=True, error_model="numpy", inline="always")
def _ipow(x, m):
    """x**m for a small integer m >= 0 by multiplication (pow() dominated the stretched steps)."""
    p = 1.0
    for _ in range(m):
        p *= x
    return p


@njit(cache=True, error_model="numpy", inline="always")
def _rpow(x, rho):
    return math.sqrt(x) if rho == 0.5 else x ** rho


@njit(cache=True, error_model="numpy")
def _rk4_stretched(W, za, zb, ta, H, msub, nth, s0, s1, P, n, mode, acc, tmark, tprev):
    """RK4 in the stretched variable theta, t = ta + H phi(theta) (see :func:`_stretch`).

    q = (s sigma)^rho is carried as a variable of its own: smooth in theta, whereas
    (s sigma_stage)^rho of an RK stage state is not (infinite slope at sigma = 0).
    dq/dtheta = H phi' rho q^(1 - 1/rho) s dsigma, and at an end that is an event its limit
    -+(s dsigma H c_m)^rho when m rho = 1 (c_m: t - t_event ~ c_m theta^m)."""
    nz = W.shape[1]
    for q in range(nz):
        W[R_Y, q] = W[za, q]
    rho = P[_ok(n) + C_RHO]
    lin = abs(msub * rho - 1.0) < 1e-9
    cm = 1.0 / (msub * _beta_mm(msub)) if (s0 and s1) else 1.0
    qq = _rpow(max(mode * _sigma(W, za, P, n), 0.0), rho)
    kq1 = 0.0
    kq2 = 0.0
    kq3 = 0.0
    kq4 = 0.0
    dth = 1.0 / nth
    for j in range(nth):
        th = j * dth
        for stage in range(4):
            if stage == 0:
                ths = th
                qs = qq
                for q in range(nz):
                    W[R_TMP, q] = W[R_Y, q]
                dst = R_K1
            elif stage == 1:
                ths = th + 0.5 * dth
                qs = qq + 0.5 * dth * kq1
                for q in range(nz):
                    W[R_TMP, q] = W[R_Y, q] + 0.5 * dth * W[R_K1, q]
                dst = R_K2
            elif stage == 2:
                ths = th + 0.5 * dth
                qs = qq + 0.5 * dth * kq2
                for q in range(nz):
                    W[R_TMP, q] = W[R_Y, q] + 0.5 * dth * W[R_K2, q]
                dst = R_K3
            else:
                ths = 1.0 if j == nth - 1 else th + dth
                qs = qq + dth * kq3
                for q in range(nz):
                    W[R_TMP, q] = W[R_Y, q] + dth * W[R_K3, q]
                dst = R_K4
            phi, dphi = _stretch(ths, msub, s0, s1)
            ts = ta + H * phi
            _, dsg = _rhs(W, R_TMP, dst, P, n, ts, _disturbance(P, n, ts), mode, acc, tmark, tprev,
                          max(qs, 0.0))
            sc = H * dphi
            for q in range(nz):
                W[dst, q] *= sc
            if ths == 0.0 and s0:
                kq = _rpow(max(mode * dsg, 0.0) * H * cm, rho) if lin else 0.0
            elif ths == 1.0 and s1:
                kq = -_rpow(max(-mode * dsg, 0.0) * H * cm, rho) if lin else 0.0
            elif qs > 0.0:
                # q^(1 - 1/rho) = q^(1 - m) when m rho = 1
                qf = 1.0 / _ipow(qs, msub - 1) if lin else qs ** (1.0 - 1.0 / rho)
                kq = sc * rho * qf * mode * dsg
            else:
                kq = 0.0
            if stage == 0:
                kq1 = kq
            elif stage == 1:
                kq2 = kq
            elif stage == 2:
                kq3 = kq
            else:
                kq4 = kq
        for q in range(nz):
            W[R_Y, q] += dth / 6.0 * (W[R_K1, q] + 2.0 * W[R_K2, q] + 2.0 * W[R_K3, q] + W[R_K4, q])
        qq += dth / 6.0 * (kq1 + 2.0 * kq2 + 2.0 * kq3 + kq4)
    for q in range(nz):
        W[zb, q] = W[R_Y, q]


@njit(cache=True, error_model="numpy")
def _advance(W, za, fa, zb, fb, ta, H, msub, nth, s0, s1, P, n, mode, acc, tmark, tprev):
    """One (sub-)step of length H from row za into row zb, f(zb) into row fb; returns
    (sigma_b, dsigma_b). ``msub > 0``: stretched variable, singular start ``s0`` / end ``s1``."""
    if msub == 0:
        _rk4(W, za, fa, zb, ta, H, _disturbance(P, n, ta + 0.5 * H), _disturbance(P, n, ta + H), P, n,
             mode, acc, tmark, tprev)
    else:
        _rk4_stretched(W, za, zb, ta, H, msub, nth, s0, s1, P, n, mode, acc, tmark, tprev)
    return _rhs(W, zb, fb, P, n, ta + H, _disturbance(P, n, ta + H), mode, acc, tmark, tprev, -1.0)


@njit(cache=True, error_model="numpy")
def _event_fn(mode, sig, P, n):
    """Event function g = cg*sigma + dg of the current mode (the mode holds while g > 0)."""
    ok = _ok(n)
    eps = P[ok + C_EPS]
    if eps > 0.0:
        if mode == 0:
            return (-1.0 if sig >= 0.0 else 1.0), eps
        return float(mode), -eps
    return float(mode), P[ok + C_B]


@njit(cache=True, error_model="numpy")
def _next_mode(mode, sig, P, n):
    if P[_ok(n) + C_EPS] > 0.0:
        if mode != 0:
            return 0
        return 1 if sig >= 0.0 else -1
    return -mode


@njit(cache=True, error_model="numpy")
def _hermite(sa, da, sb, db, H):
    """Coefficients of the cubic p(x), x in [0, 1], with p(0)=sa, p(1)=sb, p'=H*d at both ends."""
    c1 = H * da
    c2 = 3.0 * (sb - sa) - 2.0 * H * da - H * db
    c3 = 2.0 * (sa - sb) + H * da + H * db
    return sa, c1, c2, c3


@njit(cache=True, error_model="numpy")
def _cubic_extremum(c0, c1, c2, c3):
    """Point x in (0, 1) where p'(x) = c1 + 2 c2 x + 3 c3 x^2 changes sign (given p'(0) p'(1) < 0)."""
    lo, hi = 0.0, 1.0
    flo = c1
    x = 0.5
    for _ in range(60):
        x = 0.5 * (lo + hi)
        fx = c1 + 2.0 * c2 * x + 3.0 * c3 * x * x
        if (fx > 0.0) == (flo > 0.0):
            lo, flo = x, fx
        else:
            hi = x
        if hi - lo < 1e-15:
            break
    return x


@njit(cache=True, error_model="numpy")
def _cubic_root(c0, c1, c2, c3, lo, hi):
    """Root of p in [lo, hi] given p(lo) > 0 >= p(hi): Newton safeguarded by bisection."""
    x = 0.5 * (lo + hi)
    for _ in range(80):
        p = c0 + x * (c1 + x * (c2 + x * c3))
        if p > 0.0:
            lo = x
        else:
            hi = x
        dp = c1 + x * (2.0 * c2 + 3.0 * c3 * x)
        xn = x - p / dp if dp != 0.0 else 0.5 * (lo + hi)
        if not (lo < xn < hi):
            xn = 0.5 * (lo + hi)
        if abs(xn - x) < 1e-16 or hi - lo < 1e-16:
            x = xn
            break
        x = xn
    return x


@njit(cache=True, error_model="numpy")
def _dip_below(ga, da, gb, db, H):
    """True if the Hermite cubic of g over a step with g > 0 at both ends dips to <= 0, with the
    location of its minimum in [0, 1]."""
    if not (da < 0.0 and db > 0.0):
        return False, 1.0
    c0, c1, c2, c3 = _hermite(ga, da, gb, db, H)
    xm = _cubic_extremum(c0, c1, c2, c3)
    return c0 + xm * (c1 + xm * (c2 + xm * c3)) <= 0.0, xm


@njit(cache=True, error_model="numpy", inline="always")
def _track_extrema(met, sa, da, sb, db, H):
    if abs(sb) > met[M_SUP]:
        met[M_SUP] = abs(sb)
    if sb > met[M_MAX]:
        met[M_MAX] = sb
    if sb < met[M_MIN]:
        met[M_MIN] = sb
    if da * db < 0.0:
        c0, c1, c2, c3 = _hermite(sa, da, sb, db, H)
        x = _cubic_extremum(c0, c1, c2, c3)
        p = c0 + x * (c1 + x * (c2 + x * c3))
        if abs(p) > met[M_SUP]:
            met[M_SUP] = abs(p)
        if p > met[M_MAX]:
            met[M_MAX] = p
        if p < met[M_MIN]:
            met[M_MIN] = p


@njit(cache=True, error_model="numpy")
def _copy_row(W, src, dst):
    for q in range(W.shape[1]):
        W[dst, q] = W[src, q]


@njit(cache=True, error_model="numpy")
def _control(W, zr, sig, P, n, mode):
    """Control u(t) (for the record only; the dynamics compute it inline in _rhs)."""
    ok = _ok(n)
    u = W[zr, n]
    M = P[ok + C_M]
    if M > 0.0:
        u -= M * sig / P[ok + C_EPS] if mode == 0 else M * mode
    if P[ok + C_K1] > 0.0 and mode != 0 and mode * sig > 0.0:
        u -= P[ok + C_K1] * mode * (mode * sig) ** P[ok + C_RHO]
    return u


@njit(cache=True, error_model="numpy", inline="always")
def _disturbance_stages(s, co, sh, ch, alpha):
    """Rotate (sin, cos) of the disturbance phase by half a step twice: F at t + h/2 and t + h,
    and (sin, cos) at t + h."""
    s_h = s * ch + co * sh
    c_h = co * ch - s * sh
    s_1 = s_h * ch + c_h * sh
    c_1 = c_h * ch - s_h * sh
    return alpha * s_h, alpha * s_1, s_1, c_1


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

    The disturbance at the stage times comes from a rotation of (sin, cos) of its phase,
    recomputed directly every _RESYNC steps. Returns (k, sigma, dsigma, status): status 0
    reached k_stop; 1 the step from k needs the general handler (state left at step k);
    2 the step from k diverged."""
    nz = W.shape[1]
    m = nz if acc != 0 else n + 1
    ok = _ok(n)
    eps = P[ok + C_EPS]
    bh = P[ok + C_B]
    od = ok + N_CTRL
    alpha, Om, ph = P[od], P[od + 1], P[od + 2]
    sh = math.sin(0.5 * Om * h)
    ch = math.cos(0.5 * Om * h)
    oc = n * n + 2 * n
    sig = 0.0
    dsig = 0.0
    for c in range(n):
        sig += P[oc + c] * W[R_Z, c]
        dsig += P[oc + c] * W[R_FA, c]
    s = 0.0
    co = 1.0
    sync = 0
    for kk in range(k, k_stop):
        ta = t0 + kk * h
        Fh = 0.0
        F1 = 0.0
        if alpha != 0.0:
            if sync == 0:
                s = math.sin(Om * ta + ph)
                co = math.cos(Om * ta + ph)
                sync = _RESYNC
            sync -= 1
            Fh, F1, s, co = _disturbance_stages(s, co, sh, ch, alpha)
        _rk4(W, R_Z, R_FA, R_ZB, ta, h, Fh, F1, P, n, mode, acc, tmark, tprev)
        sb, db = _rhs(W, R_ZB, R_FB, P, n, ta + h, F1, mode, acc, tmark, tprev, -1.0)
        if _needs_care(mode, sig, dsig, sb, db, eps, bh, h, look):
            return kk, sig, dsig, 1
        if not (np.isfinite(sb) and np.isfinite(db)):
            return kk, sig, dsig, 2
        for q in range(n + 1):
            if not (abs(W[R_ZB, q]) <= bound):
                return kk, sig, dsig, 2
        if ar:
            _track_extrema(met, sig, dsig, sb, db, h)
        for q in range(m):
            W[R_Z, q] = W[R_ZB, q]
            W[R_FA, q] = W[R_FB, q]
        sig = sb
        dsig = db
    return k_stop, sig, dsig, 0


@njit(cache=True, error_model="numpy", inline="always")
def _f3(x0, x1, x2, v, F, mode, cf):
    """The right-hand side of :func:`_rhs` for n = 3 on scalars (cf: see :func:`_coefficients3`)."""
    sig = cf[18] * x0 + cf[19] * x1 + cf[20] * x2
    u = v
    M = cf[21]
    if M > 0.0:
        u -= M * sig / cf[22] if mode == 0 else M * mode
    k1 = cf[23]
    if k1 > 0.0 and mode != 0:
        a = mode * sig
        if a > 0.0:
            u -= k1 * mode * (math.sqrt(a) if cf[24] == 0.5 else a ** cf[24])
    d0 = cf[0] * x0 + cf[1] * x1 + cf[2] * x2 + cf[9] * u + cf[12] * F
    d1 = cf[3] * x0 + cf[4] * x1 + cf[5] * x2 + cf[10] * u + cf[13] * F
    d2 = cf[6] * x0 + cf[7] * x1 + cf[8] * x2 + cf[11] * u + cf[14] * F
    return d0, d1, d2, -cf[25] * mode, sig, cf[18] * d0 + cf[19] * d1 + cf[20] * d2


@njit(cache=True, error_model="numpy")
def _coefficients3(P):
    """A (9), Bu (3), Bf (3), unused (3), C (3), M, eps, k1, rho, k2 of a 3-state loop as a tuple:
    scalars the compiler keeps in registers, where array reads must be reloaded after every store
    (it cannot prove that the work and parameter arrays do not alias)."""
    ok = _ok(3)
    return (P[0], P[1], P[2], P[3], P[4], P[5], P[6], P[7], P[8], P[9], P[10], P[11], P[12], P[13],
            P[14], 0.0, 0.0, 0.0, P[15], P[16], P[17], P[ok + C_M], P[ok + C_EPS], P[ok + C_K1],
            P[ok + C_RHO], P[ok + C_K2])


@njit(cache=True, error_model="numpy", inline="always")
def _acc_rates(sig, dsig, t, acc, tmark, tprev):
    """Rates of the accumulators [Q, R, S, Cc] (see :func:`_rhs`)."""
    d2 = dsig * dsig
    q = d2 if (acc & 1) else 0.0
    r = d2 if (acc & 2) else 0.0
    s = 0.0
    c = 0.0
    if acc & 4:
        phi = _TWO_PI * (t - tmark) / tprev
        s = sig * math.sin(phi)
        c = sig * math.cos(phi)
    return q, r, s, c


@njit(cache=True, error_model="numpy")
def _fast_steps3(W, P, k, k_stop, t0, h, mode, acc, tmark, tprev, met, ar, bound, look):
    """:func:`_fast_steps` for 3-state loops (the paper-000 loop, 002's first-order actuator),
    the same arithmetic on scalars. Leaves the state and f(state) in rows R_Z, R_FA."""
    cf = _coefficients3(P)
    ok = _ok(3)
    eps = P[ok + C_EPS]
    bh = P[ok + C_B]
    od = ok + N_CTRL
    alpha, Om, ph = P[od], P[od + 1], P[od + 2]
    sh = math.sin(0.5 * Om * h)
    ch = math.cos(0.5 * Om * h)
    x0, x1, x2, v = W[R_Z, 0], W[R_Z, 1], W[R_Z, 2], W[R_Z, 3]
    aQ, aR, aS, aC = W[R_Z, 4], W[R_Z, 5], W[R_Z, 6], W[R_Z, 7]
    d0, d1, d2, dv = W[R_FA, 0], W[R_FA, 1], W[R_FA, 2], W[R_FA, 3]
    rq, rr, rs, rc = W[R_FA, 4], W[R_FA, 5], W[R_FA, 6], W[R_FA, 7]
    sig = cf[18] * x0 + cf[19] * x1 + cf[20] * x2
    dsig = cf[18] * d0 + cf[19] * d1 + cf[20] * d2
    s = 0.0
    co = 1.0
    sync = 0
    status = 0
    kk = k
    h2 = 0.5 * h
    h6 = h / 6.0
    while kk < k_stop:
        ta = t0 + kk * h
        Fh = 0.0
        F1 = 0.0
        s_1 = s
        c_1 = co
        if alpha != 0.0:
            if sync == 0:
                s = math.sin(Om * ta + ph)
                co = math.cos(Om * ta + ph)
                sync = _RESYNC
            sync -= 1
            Fh, F1, s_1, c_1 = _disturbance_stages(s, co, sh, ch, alpha)
        e0, e1, e2, ev, sg2, ds2 = _f3(x0 + h2 * d0, x1 + h2 * d1, x2 + h2 * d2, v + h2 * dv, Fh, mode, cf)
        g0, g1, g2, gv, sg3, ds3 = _f3(x0 + h2 * e0, x1 + h2 * e1, x2 + h2 * e2, v + h2 * ev, Fh, mode, cf)
        p0, p1, p2, pv, sg4, ds4 = _f3(x0 + h * g0, x1 + h * g1, x2 + h * g2, v + h * gv, F1, mode, cf)
        y0 = x0 + h6 * (d0 + 2.0 * e0 + 2.0 * g0 + p0)
        y1 = x1 + h6 * (d1 + 2.0 * e1 + 2.0 * g1 + p1)
        y2 = x2 + h6 * (d2 + 2.0 * e2 + 2.0 * g2 + p2)
        yv = v + h6 * (dv + 2.0 * ev + 2.0 * gv + pv)
        b0, b1, b2, bv, sb, db = _f3(y0, y1, y2, yv, F1, mode, cf)
        if _needs_care(mode, sig, dsig, sb, db, eps, bh, h, look):
            status = 1
            break
        if not (np.isfinite(sb) and np.isfinite(db)):
            status = 2
            break
        if not (abs(y0) <= bound and abs(y1) <= bound and abs(y2) <= bound and abs(yv) <= bound):
            status = 2
            break
        if acc != 0:
            q2, r2, s2, c2 = _acc_rates(sg2, ds2, ta + h2, acc, tmark, tprev)
            q3, r3, s3, c3 = _acc_rates(sg3, ds3, ta + h2, acc, tmark, tprev)
            q4, r4, s4, c4 = _acc_rates(sg4, ds4, ta + h, acc, tmark, tprev)
            aQ += h6 * (rq + 2.0 * q2 + 2.0 * q3 + q4)
            aR += h6 * (rr + 2.0 * r2 + 2.0 * r3 + r4)
            aS += h6 * (rs + 2.0 * s2 + 2.0 * s3 + s4)
            aC += h6 * (rc + 2.0 * c2 + 2.0 * c3 + c4)
            rq, rr, rs, rc = _acc_rates(sb, db, ta + h, acc, tmark, tprev)
        if ar:
            _track_extrema(met, sig, dsig, sb, db, h)
        x0, x1, x2, v = y0, y1, y2, yv
        d0, d1, d2, dv = b0, b1, b2, bv
        sig = sb
        dsig = db
        s = s_1
        co = c_1
        kk += 1
    W[R_Z, 0], W[R_Z, 1], W[R_Z, 2], W[R_Z, 3] = x0, x1, x2, v
    W[R_Z, 4], W[R_Z, 5], W[R_Z, 6], W[R_Z, 7] = aQ, aR, aS, aC
    W[R_FA, 0], W[R_FA, 1], W[R_FA, 2], W[R_FA, 3] = d0, d1, d2, dv
    W[R_FA, 4], W[R_FA, 5], W[R_FA, 6], W[R_FA, 7] = rq, rr, rs, rc
    return kk, sig, dsig, status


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
            for it in range(_MAX_NEWTON):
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

"""Sub-steps next to a switch of the |sigma|^rho term: RK4 in a stretched time variable.

With t - t_event ~ theta^m and m rho integral the solution is a power series in theta; w = |sigma|^(1/m)
is carried as a variable of its own and |sigma|^rho = w^(m rho) (see :mod:`chatter_gym.sim._kernel.driver`
and docs/simulation.md for the order this gives)."""

from __future__ import annotations

import math

from numba import njit

from .field import _harmonic_at, _ipow, _o_ctrl, _rhs, _rhs_at, _rotated, _sigma
from .law import rpow as _rpow
from .layout import C_RHO, INTEGRAL_TOL, R_K1, R_K2, R_K3, R_K4, R_TMP, R_Y
from .steps import _rk4

INF = math.inf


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


@njit(cache=True, error_model="numpy")
def _w_exponents(rho, msub, s0, s1):
    """Exponents of the carried w = (s sigma)^(1/m) for :func:`_rk4_stretched`:
    ``(lin, inv_m, kpow, kint, integral, cm)``; |sigma|^rho = w^kpow, integral when m rho is."""
    lin = abs(msub * rho - 1.0) < INTEGRAL_TOL
    # for m rho = 1 written with rho itself (w = q: the original arithmetic)
    inv_m = rho if lin else 1.0 / msub
    kpow = msub * rho
    kint = int(kpow + 0.5)
    integral = abs(kpow - kint) < INTEGRAL_TOL
    cm = 1.0 / (msub * _beta_mm(msub)) if (s0 and s1) else 1.0
    return lin, inv_m, kpow, kint, integral, cm


@njit(cache=True, error_model="numpy")
def _dw_dtheta(ths, qs, dsg, sc, H, cm, inv_m, msub, mode, s0, s1):
    """dw/dtheta at a stage: its limit at an end that is an event, else sc w^(1 - m) s dsigma / m."""
    if ths == 0.0 and s0:
        return _rpow(max(mode * dsg, 0.0) * H * cm, inv_m)
    if ths == 1.0 and s1:
        return -_rpow(max(-mode * dsg, 0.0) * H * cm, inv_m)
    if qs > 0.0:
        qf = 1.0 / _ipow(qs, msub - 1)  # w^(1 - m)
        return sc * inv_m * qf * mode * dsg
    return 0.0


@njit(cache=True, error_model="numpy")
def _w_left_range(ths, qs, s0, s1):
    """w at a stage of :func:`_rk4_stretched` is outside (0, inf) other than at an end that is an
    event: the sub-step ran through the next zero of sigma, where dw/dtheta ~ w^(1 - m) is singular.
    Never so in a sub-step that ends at or before the next event; in the real sliding mode of the
    STA on 1000/s (F7) the numerical sigma crosses 0 ~1e-6 s after an event, well inside a 3e-5 s
    step (the |sigma|^rho term is stiff next to sigma = 0), and such sub-steps returned sigma of
    1e11..1e18 from sigma ~ 1e-47."""
    return not (0.0 < qs < INF) and not ((ths == 0.0 and s0) or (ths == 1.0 and s1))


@njit(cache=True, error_model="numpy")
def _rk4_stretched(W, za, zb, ta, H, msub, nth, s0, s1, P, n, mode, acc, tmark, tprev, anc):
    """RK4 in the stretched variable theta, t = ta + H phi(theta) (see :func:`_stretch`).

    w = (s sigma)^(1/m) is carried as a variable of its own: ~ theta near an event, smooth in theta,
    whereas (s sigma_stage)^rho of an RK stage state is not (infinite slope at sigma = 0). The
    control uses |sigma|^rho = w^(m rho) (an integer power when m rho is integral).
    dw/dtheta = H phi' w^(1 - m) s dsigma / m, and at an end that is an event its limit
    -+(s dsigma H c_m)^(1/m) (c_m: t - t_event ~ c_m theta^m). Carrying q = w^(m rho) itself
    instead, as was done for every rho, is right only for m rho = 1: for m rho > 1, dq/dtheta
    vanishes at the event and q = 0 is a fixed point of the RK stages, so the |sigma|^rho term
    was dropped over the whole sub-step (or, from a rounding-size sigma, amplified by q^(1 - 1/rho)).
    Returns whether the sub-step ran through a zero of sigma (:func:`_w_left_range`): its state is then garbage."""
    nz = W.shape[1]
    crossed = False
    for q in range(nz):
        W[R_Y, q] = W[za, q]
    lin, inv_m, kpow, kint, integral, cm = _w_exponents(P[_o_ctrl(n) + C_RHO], msub, s0, s1)
    # at a start that is an event w = 0 exactly: sigma there is rounding-size, and its 1/m-th power
    # (4e-4 of 1e-17 for m = 5, 1e-2 for m = 9) is not, while the stages of dw/dtheta amplify the
    # error in w (d/dw of w^(1 - m) is (1 - m)/theta there). m rho = 1 keeps its original arithmetic.
    qq = 0.0 if (s0 and not lin) else _rpow(max(mode * _sigma(W, za, P, n), 0.0), inv_m)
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
            crossed = crossed or _w_left_range(ths, qs, s0, s1)
            phi, dphi = _stretch(ths, msub, s0, s1)
            ts = ta + H * phi
            ws = max(qs, 0.0)
            if not lin:
                ws = _ipow(ws, kint) if integral else ws ** kpow
            _, dsg = _rhs_at(W, R_TMP, dst, P, n, ts, _rotated(anc[0], H * phi), mode, acc, tmark, tprev, ws,
                             _harmonic_at(anc[1], H * phi))
            sc = H * dphi
            for q in range(nz):
                W[dst, q] *= sc
            kq = _dw_dtheta(ths, qs, dsg, sc, H, cm, inv_m, msub, mode, s0, s1)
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
    return crossed or not (qq < INF and (s1 or qq > 0.0))  # w reaches 0 only at an end that is an event


@njit(cache=True, error_model="numpy")
def _advance(W, za, fa, zb, fb, ta, H, msub, nth, s0, s1, P, n, mode, acc, tmark, tprev, anc):
    """One (sub-)step of length H from row za into row zb, f(zb) into row fb; returns
    (sigma_b, dsigma_b, crossed). ``msub > 0``: stretched variable, singular start ``s0`` / end
    ``s1``; ``crossed``: the stretched sub-step ran through a zero of sigma (its state is not valid,
    see :func:`_rk4_stretched`); a plain RK4 step is valid everywhere (False)."""
    crossed = False
    F1 = _rotated(anc[0], H)
    hp1 = _harmonic_at(anc[1], H)
    if msub == 0:
        _rk4(W, za, fa, zb, ta, H, _rotated(anc[0], 0.5 * H), F1, P, n, mode, acc, tmark, tprev,
             _harmonic_at(anc[1], 0.5 * H), hp1)
    else:
        crossed = _rk4_stretched(W, za, zb, ta, H, msub, nth, s0, s1, P, n, mode, acc, tmark, tprev, anc)
    sb, db = _rhs(W, zb, fb, P, n, ta + H, F1, mode, acc, tmark, tprev, -1.0, hp1)
    return sb, db, crossed

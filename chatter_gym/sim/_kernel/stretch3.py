r"""The sub-steps of the careful step for 3-state loops on scalars: a state row is an 8-tuple
[x0, x1, x2, v, Q, R, S, Cc] the compiler keeps in registers, where the generic code
(:mod:`~chatter_gym.sim._kernel.field`, :mod:`~chatter_gym.sim._kernel.steps`,
:mod:`~chatter_gym.sim._kernel.stretch`) reads and writes the work rows of W.

Every function here performs the floating-point operations of its generic counterpart in the same
order (sums started from 0.0, the same association), so the numbers are the same bit for bit
(tested against the generic path on random loops). Outside the measurement window (``acc == 0``)
the generic code leaves the accumulator columns of W untouched; within one kernel call they are
then all 0 (W starts at 0 and ``acc`` only grows), which is what the rates 0.0 here reproduce.

``cf`` is :func:`~chatter_gym.sim._kernel.field._coefficients3` of the loop; ``anc`` the anchors
at the sub-step's start (:func:`~chatter_gym.sim._kernel.field._anchors`), from which the stages
take F and the first harmonic's phase by rotation; ``dist`` = (alpha, Omega, phase) where F is
evaluated directly.
"""

from __future__ import annotations

import math

from numba import njit

from .field import _acc_rates, _field3, _harmonic_at, _ipow, _rotated, _sigma3
from .law import rpow as _rpow
from .layout import T_RHO
from .stretch import _dw_dtheta, _stretch, _w_exponents, _w_left_range

INF = math.inf


@njit(cache=True, error_model="numpy")
def _dist3(dist, t):
    """:func:`~chatter_gym.sim._kernel.field._disturbance` of the loop at t."""
    a = dist[0]
    return a * math.sin(dist[1] * t + dist[2]) if a != 0.0 else 0.0


@njit(cache=True, error_model="numpy")
def _rhs3(z, t, F, mode, acc, tmark, tprev, qv, cf, hp=None):
    """:func:`~chatter_gym.sim._kernel.field._rhs` of row z: returns (f, sigma, dsigma)."""
    d0, d1, d2, dv, sig, dsig = _field3(z[0], z[1], z[2], z[3], F, mode, qv, cf)
    rq, rr, rs, rc = _acc_rates(sig, dsig, t, acc, tmark, tprev, hp)  # all 0.0 for acc == 0
    return (d0, d1, d2, dv, rq, rr, rs, rc), sig, dsig


@njit(cache=True, error_model="numpy", inline="always")
def _axpy(z, a, k):
    """z + a k componentwise (a row plus a scaled rate row)."""
    return (z[0] + a * k[0], z[1] + a * k[1], z[2] + a * k[2], z[3] + a * k[3],
            z[4] + a * k[4], z[5] + a * k[5], z[6] + a * k[6], z[7] + a * k[7])


@njit(cache=True, error_model="numpy", inline="always")
def _scale(k, s):
    return (k[0] * s, k[1] * s, k[2] * s, k[3] * s, k[4] * s, k[5] * s, k[6] * s, k[7] * s)


@njit(cache=True, error_model="numpy", inline="always")
def _rk4_sum(z, c, k1, k2, k3, k4):
    """z + c (k1 + 2 k2 + 2 k3 + k4), associated as the generic loops do."""
    return (z[0] + c * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
            z[1] + c * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
            z[2] + c * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]),
            z[3] + c * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3]),
            z[4] + c * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4]),
            z[5] + c * (k1[5] + 2.0 * k2[5] + 2.0 * k3[5] + k4[5]),
            z[6] + c * (k1[6] + 2.0 * k2[6] + 2.0 * k3[6] + k4[6]),
            z[7] + c * (k1[7] + 2.0 * k2[7] + 2.0 * k3[7] + k4[7]))


@njit(cache=True, error_model="numpy")
def _rk4_3(z, f, ta, H, Fh, F1, mode, acc, tmark, tprev, cf, hph=None, hp1=None):
    """:func:`~chatter_gym.sim._kernel.steps._rk4` from (z, f(z)); returns the end row. With
    ``acc == 0`` the accumulators (all 0, see the module docstring) are left as they are."""
    h2 = 0.5 * H
    k2, _, _ = _rhs3(_axpy(z, h2, f), ta + h2, Fh, mode, acc, tmark, tprev, -1.0, cf, hph)
    k3, _, _ = _rhs3(_axpy(z, h2, k2), ta + h2, Fh, mode, acc, tmark, tprev, -1.0, cf, hph)
    k4, _, _ = _rhs3(_axpy(z, H, k3), ta + H, F1, mode, acc, tmark, tprev, -1.0, cf, hp1)
    zb = _rk4_sum(z, H / 6.0, f, k2, k3, k4)
    if acc == 0:
        return (zb[0], zb[1], zb[2], zb[3], z[4], z[5], z[6], z[7])
    return zb


@njit(cache=True, error_model="numpy", inline="always")
def _stretched_stage(tmp, ths, qs, ta, H, msub, s0, s1, ex, mode, acc, tmark, tprev, cf, anc):
    """One stage of :func:`_rk4_stretched3` at the stage row ``tmp``: (H phi' f, dw/dtheta, crossed)."""
    lin, inv_m, kpow, kint, integral, cm = ex
    crossed = _w_left_range(ths, qs, s0, s1)
    phi, dphi = _stretch(ths, msub, s0, s1)
    ts = ta + H * phi
    ws = max(qs, 0.0)
    if not lin:
        ws = _ipow(ws, kint) if integral else ws ** kpow
    k, _, dsg = _rhs3(tmp, ts, _rotated(anc[0], H * phi), mode, acc, tmark, tprev, ws, cf,
                      _harmonic_at(anc[1], H * phi))
    sc = H * dphi
    kq = _dw_dtheta(ths, qs, dsg, sc, H, cm, inv_m, msub, mode, s0, s1)
    return _scale(k, sc), kq, crossed


@njit(cache=True, error_model="numpy")
def _rk4_stretched3(z, ta, H, msub, nth, s0, s1, mode, acc, tmark, tprev, cf, anc):
    """:func:`~chatter_gym.sim._kernel.stretch._rk4_stretched` from row z: (end row, crossed)."""
    crossed = False
    ex = _w_exponents(cf[T_RHO], msub, s0, s1)
    lin, inv_m = ex[0], ex[1]
    y = z
    qq = 0.0 if (s0 and not lin) else _rpow(max(mode * _sigma3(z[0], z[1], z[2], cf), 0.0), inv_m)
    dth = 1.0 / nth
    for j in range(nth):
        th = j * dth
        k1, kq1, c1 = _stretched_stage(y, th, qq, ta, H, msub, s0, s1, ex, mode, acc, tmark, tprev, cf, anc)
        k2, kq2, c2 = _stretched_stage(_axpy(y, 0.5 * dth, k1), th + 0.5 * dth, qq + 0.5 * dth * kq1, ta, H, msub,
                                       s0, s1, ex, mode, acc, tmark, tprev, cf, anc)
        k3, kq3, c3 = _stretched_stage(_axpy(y, 0.5 * dth, k2), th + 0.5 * dth, qq + 0.5 * dth * kq2, ta, H, msub,
                                       s0, s1, ex, mode, acc, tmark, tprev, cf, anc)
        th4 = 1.0 if j == nth - 1 else th + dth
        k4, kq4, c4 = _stretched_stage(_axpy(y, dth, k3), th4, qq + dth * kq3, ta, H, msub, s0, s1, ex, mode, acc,
                                       tmark, tprev, cf, anc)
        crossed = crossed or c1 or c2 or c3 or c4
        y = _rk4_sum(y, dth / 6.0, k1, k2, k3, k4)
        qq += dth / 6.0 * (kq1 + 2.0 * kq2 + 2.0 * kq3 + kq4)
    return y, crossed or not (qq < INF and (s1 or qq > 0.0))


@njit(cache=True, error_model="numpy")
def _advance3(z, f, ta, H, msub, nth, s0, s1, mode, acc, tmark, tprev, cf, anc):
    """:func:`~chatter_gym.sim._kernel.stretch._advance` from (z, f(z)): returns
    (zb, f(zb), sigma_b, dsigma_b, crossed)."""
    crossed = False
    F1 = _rotated(anc[0], H)
    hp1 = _harmonic_at(anc[1], H)
    if msub == 0:
        zb = _rk4_3(z, f, ta, H, _rotated(anc[0], 0.5 * H), F1, mode, acc, tmark, tprev, cf,
                    _harmonic_at(anc[1], 0.5 * H), hp1)
    else:
        zb, crossed = _rk4_stretched3(z, ta, H, msub, nth, s0, s1, mode, acc, tmark, tprev, cf, anc)
    fb, sb, db = _rhs3(zb, ta + H, F1, mode, acc, tmark, tprev, -1.0, cf, hp1)
    return zb, fb, sb, db, crossed

"""The vector field of one loop on packed arrays: parameter vector P and work rows W.

P = [A (n*n, row-major), Bu (n), Bf (n), C (n), Cu (n), Du, ctrl (7), dist (3)]; a state row of W
is [X (n), v, Q, R, S, Cc] (see :mod:`chatter_gym.sim._kernel.driver`).
"""

from __future__ import annotations

import math

from numba import njit

from .layout import _TWO_PI, ACC_H, ACC_Q, ACC_R, C_EPS, C_K1, C_K2, C_M, C_RHO, E_C, E_Q, E_R, E_S, E_V, N_CTRL


# Offsets in the packed parameter vector P = [A (n*n), Bu, Bf, C, Cu (n each), Du, ctrl, dist]
@njit(cache=True, error_model="numpy", inline="always")
def _o_bu(n):
    return n * n


@njit(cache=True, error_model="numpy", inline="always")
def _o_bf(n):
    return n * n + n


@njit(cache=True, error_model="numpy", inline="always")
def _o_c(n):
    return n * n + 2 * n


@njit(cache=True, error_model="numpy", inline="always")
def _o_cu(n):
    return n * n + 3 * n


@njit(cache=True, error_model="numpy", inline="always")
def _o_du(n):
    return n * n + 4 * n


@njit(cache=True, error_model="numpy")
def _ok(n):
    """Offset of ctrl in P."""
    return n * n + 4 * n + 1


@njit(cache=True, error_model="numpy", inline="always")
def _o_dist(n):
    """Offset of the disturbance [alpha, Omega, phase] in P."""
    return _ok(n) + N_CTRL


@njit(cache=True, error_model="numpy")
def pack_parameters(A, Bu, Bf, C, Cu, Du, ctrl, dist, P, n):
    """P of a loop whose first n states are real (the rest is the batch's zero padding)."""
    for r in range(n):
        for c in range(n):
            P[r * n + c] = A[r, c]
    for r in range(n):
        P[_o_bu(n) + r] = Bu[r]
        P[_o_bf(n) + r] = Bf[r]
        P[_o_c(n) + r] = C[r]
        P[_o_cu(n) + r] = Cu[r]
    P[_o_du(n)] = Du
    ok = _ok(n)
    for j in range(N_CTRL):
        P[ok + j] = ctrl[j]
    for j in range(3):
        P[_o_dist(n) + j] = dist[j]


@njit(cache=True, error_model="numpy")
def _disturbance(P, n, t):
    od = _o_dist(n)
    a = P[od]
    return a * math.sin(P[od + 1] * t + P[od + 2]) if a != 0.0 else 0.0


@njit(cache=True, error_model="numpy")
def _sigma(W, zr, P, n):
    oc = _o_c(n)
    s = 0.0
    for c in range(n):
        s += P[oc + c] * W[zr, c]
    return s


@njit(cache=True, error_model="numpy", inline="always")
def _ipow(x, m):
    """x**m for a small integer m >= 0 by multiplication (pow() dominated the stretched steps)."""
    p = 1.0
    for _ in range(m):
        p *= x
    return p


@njit(cache=True, error_model="numpy", inline="always")
def _rpow(x, rho):
    """|sigma|^rho: sqrt for the super-twisting exponent, pow otherwise."""
    return math.sqrt(x) if rho == 0.5 else x ** rho


@njit(cache=True, error_model="numpy", inline="always")
def _rhs(W, zr, dr, P, n, t, F, mode, acc, tmark, tprev, qv):
    """Right-hand side of row ``zr`` into row ``dr`` in mode ``mode`` with disturbance value ``F``;
    returns (sigma, dsigma/dt). A state row is [X (n), v, Q, R, S, Cc].

    ``qv >= 0`` is the value of :math:`|\\sigma|^\\rho` to use (carried as its own variable in stretched
    sub-steps, where computing it from the stage state would be ill-conditioned); ``qv < 0``: from
    the state. ``acc`` is the bit mask of active accumulators: 1 Q, 2 R, 4 harmonic.
    """
    ob = _o_bu(n)
    of = _o_bf(n)
    oc = _o_c(n)
    ok = _ok(n)
    sig = 0.0
    for c in range(n):
        sig += P[oc + c] * W[zr, c]
    M = P[ok + C_M]
    k1 = P[ok + C_K1]
    u = W[zr, n + E_V]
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
                u -= k1 * mode * _rpow(a, rho)
    dsig = 0.0
    for r in range(n):
        xd = P[ob + r] * u + P[of + r] * F
        for c in range(n):
            xd += P[r * n + c] * W[zr, c]
        W[dr, r] = xd
        dsig += P[oc + r] * xd
    W[dr, n + E_V] = -P[ok + C_K2] * mode
    if acc != 0:
        d2 = dsig * dsig
        W[dr, n + E_Q] = d2 if (acc & ACC_Q) else 0.0
        W[dr, n + E_R] = d2 if (acc & ACC_R) else 0.0
        if acc & ACC_H:
            phi = _TWO_PI * (t - tmark) / tprev
            W[dr, n + E_S] = sig * math.sin(phi)
            W[dr, n + E_C] = sig * math.cos(phi)
        else:
            W[dr, n + E_S] = 0.0
            W[dr, n + E_C] = 0.0
    return sig, dsig


@njit(cache=True, error_model="numpy")
def _control(W, zr, sig, P, n, mode):
    """Control u(t) (for the record only; the dynamics compute it inline in _rhs)."""
    ok = _ok(n)
    u = W[zr, n + E_V]
    M = P[ok + C_M]
    if M > 0.0:
        u -= M * sig / P[ok + C_EPS] if mode == 0 else M * mode
    if P[ok + C_K1] > 0.0 and mode != 0 and mode * sig > 0.0:
        u -= P[ok + C_K1] * mode * _rpow(mode * sig, P[ok + C_RHO])
    return u

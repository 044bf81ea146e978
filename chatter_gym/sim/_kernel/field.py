"""The vector field of one loop on packed arrays (parameter vector P and work rows W), and of a
3-state loop on scalars; both call the one control law, :mod:`~chatter_gym.sim._kernel.law`.

P = [A (n*n, row-major), Bu (n), Bf (n), C (n), Cu (n), Du, ctrl (7), dist (3)]; a state row of W
is [X (n), v, Q, R, S, Cc] (see :mod:`chatter_gym.sim._kernel.driver`).
"""

from __future__ import annotations

import math

from numba import njit

from .law import control, integrator_rate
from .layout import (_TWO_PI, ACC_H, ACC_Q, ACC_R, C_EPS, C_K1, C_K2, C_M, C_RHO, E_C, E_Q, E_R, E_S, E_V, N_CTRL,
                     T_A, T_BF, T_BU, T_C, T_EPS, T_K1, T_K2, T_M, T_RHO)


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


@njit(cache=True, error_model="numpy", inline="always")
def _o_ctrl(n):
    """Offset of the controller row (ctrl, N_CTRL columns) in P."""
    return n * n + 4 * n + 1


@njit(cache=True, error_model="numpy", inline="always")
def _o_dist(n):
    """Offset of the disturbance [alpha, Omega, phase] in P."""
    return _o_ctrl(n) + N_CTRL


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
    ok = _o_ctrl(n)
    for j in range(N_CTRL):
        P[ok + j] = ctrl[j]
    for j in range(3):
        P[_o_dist(n) + j] = dist[j]


@njit(cache=True, error_model="numpy")
def _disturbance(P, n, t):
    od = _o_dist(n)
    a = P[od]
    return a * math.sin(P[od + 1] * t + P[od + 2]) if a != 0.0 else 0.0


#: the rotation of the disturbance by x = Omega delta takes the Taylor series of sin and cos up to
#: |x| = ROTATION_TAYLOR, and math.sin / math.cos beyond. Their length follows |x| (most rotations
#: are of a fraction of a step, |x| << 1): up to |x| = ROTATION_TIERS[i] the terms up to x^(2K + 1)
#: (sin) and x^(2K) (cos), K = ROTATION_TERMS[i], leave a first omitted term below 2^-60 of the sum
ROTATION_TAYLOR = 1.0
ROTATION_TIERS = (0.03125, 0.25, ROTATION_TAYLOR)
ROTATION_TERMS = (4, 6, 9)
_SIN_TAYLOR = tuple((-1.0) ** k / math.factorial(2 * k + 1) for k in range(1, 10))
_COS_TAYLOR = tuple((-1.0) ** k / math.factorial(2 * k) for k in range(1, 10))


@njit(cache=True, error_model="numpy")
def _rotation(x):
    """(sin x, cos x): their Taylor series (as long as |x| needs, see ROTATION_TIERS) up to
    ROTATION_TAYLOR, math.sin / math.cos beyond."""
    ax = abs(x)
    if ax > ROTATION_TAYLOR:
        return math.sin(x), math.cos(x)
    top = ROTATION_TERMS[0] if ax <= ROTATION_TIERS[0] else (
        ROTATION_TERMS[1] if ax <= ROTATION_TIERS[1] else ROTATION_TERMS[2])
    x2 = x * x
    s = _SIN_TAYLOR
    c = _COS_TAYLOR
    ps = s[top - 1]
    pc = c[top - 1]
    for k in range(top - 2, -1, -1):
        ps = s[k] + x2 * ps
        pc = c[k] + x2 * pc
    return x + x * (x2 * ps), 1.0 + x2 * pc


@njit(cache=True, error_model="numpy")
def _anchors(alpha, Om, ph, t, acc, tmark, tprev):
    r"""The phasors a careful step's sub-steps from t rotate (:func:`_rotated`,
    :func:`_harmonic_at`): ((alpha sin, alpha cos of the disturbance's phase at t, Omega), (sin,
    cos of the first harmonic's phase :math:`2\pi (t - t_{mark}) / T_{prev}` at t,
    :math:`2\pi / T_{prev}`)); each (0, 0, 0) or (0, 1, 0) when there is none."""
    dist = (0.0, 0.0, 0.0)
    if alpha != 0.0:
        x = Om * t + ph
        dist = (alpha * math.sin(x), alpha * math.cos(x), Om)
    harm = (0.0, 1.0, 0.0)
    if acc & ACC_H:
        phi = _TWO_PI * (t - tmark) / tprev
        harm = (math.sin(phi), math.cos(phi), _TWO_PI / tprev)
    return dist, harm


@njit(cache=True, error_model="numpy")
def _rotated(anc, delta):
    r"""F at :math:`t_a + \delta` from the anchor at :math:`t_a` (``anc`` = :func:`_anchors`'
    first): :math:`\alpha \sin(\Omega t_a + \varphi + \Omega\delta)` by the angle sum, so that
    the stages of a sub-step cost no trigonometric call (the anchor's two serve all of them)."""
    aS, aC, Om = anc
    if Om == 0.0:
        return aS
    sx, cx = _rotation(Om * delta)
    return aS * cx + aC * sx


@njit(cache=True, error_model="numpy")
def _harmonic_at(han, delta):
    """(sin, cos) of the first harmonic's phase at t_a + delta from the anchor at t_a (``han`` =
    :func:`_anchors`' second), as :func:`_rotated` does the disturbance."""
    hs, hc, w = han
    if w == 0.0:
        return hs, hc
    sx, cx = _rotation(w * delta)
    return hs * cx + hc * sx, hc * cx - hs * sx


@njit(cache=True, error_model="numpy")
def _sigma(W, zr, P, n):
    """sigma = C x of row ``zr``, summed from the first term as every path sums it (n >= 1)."""
    oc = _o_c(n)
    s = P[oc] * W[zr, 0]
    for c in range(1, n):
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
def _acc_rates(sig, dsig, t, acc, tmark, tprev, hp=None):
    """Rates of the accumulators [Q, R, S, Cc]: (dsigma)^2 for Q and R, the first-harmonic
    projections of sigma on the previous period for S and Cc (``acc``: the bit mask of the active
    ones: 1 Q, 2 R, 4 harmonic; an inactive one has rate 0). ``hp``: (sin, cos) of the harmonic's
    phase at t where the caller has them (the fast paths rotate them step by step), else None."""
    d2 = dsig * dsig
    q = d2 if (acc & ACC_Q) else 0.0
    r = d2 if (acc & ACC_R) else 0.0
    s = 0.0
    c = 0.0
    if acc & ACC_H:
        if hp is None:
            phi = _TWO_PI * (t - tmark) / tprev
            s = sig * math.sin(phi)
            c = sig * math.cos(phi)
        else:
            s = sig * hp[0]
            c = sig * hp[1]
    return q, r, s, c


@njit(cache=True, error_model="numpy", inline="always")
def _rhs(W, zr, dr, P, n, t, F, mode, acc, tmark, tprev, qv, hp=None):
    """Right-hand side of row ``zr`` into row ``dr`` in mode ``mode`` with disturbance value ``F``;
    returns (sigma, dsigma/dt). A state row is [X (n), v, Q, R, S, Cc].

    ``qv``: see :func:`~chatter_gym.sim._kernel.law.control`. ``acc`` is the bit mask of active
    accumulators (:func:`_acc_rates`); with ``acc == 0`` their rates are not written.
    """
    ob = _o_bu(n)
    of = _o_bf(n)
    oc = _o_c(n)
    ok = _o_ctrl(n)
    # every sum from its first term, A x before B_u u + B_f F (u waits for sigma and the law: the
    # products of A x do not), the order of _field3
    sig = P[oc] * W[zr, 0]
    for c in range(1, n):
        sig += P[oc + c] * W[zr, c]
    u = control(sig, W[zr, n + E_V], mode, qv, P[ok + C_M], P[ok + C_EPS], P[ok + C_K1], P[ok + C_RHO])
    dsig = 0.0
    for r in range(n):
        xd = P[r * n] * W[zr, 0]
        for c in range(1, n):
            xd += P[r * n + c] * W[zr, c]
        xd += P[ob + r] * u
        xd += P[of + r] * F
        W[dr, r] = xd
        dsig = P[oc] * xd if r == 0 else dsig + P[oc + r] * xd
    W[dr, n + E_V] = integrator_rate(mode, P[ok + C_K2])
    if acc != 0:
        rates = _acc_rates(sig, dsig, t, acc, tmark, tprev, hp)
        W[dr, n + E_Q], W[dr, n + E_R], W[dr, n + E_S], W[dr, n + E_C] = rates
    return sig, dsig


@njit(cache=True, error_model="numpy")
def _rhs_at(W, zr, dr, P, n, t, F, mode, acc, tmark, tprev, qv, hp=None):
    """:func:`_rhs` as a call: compiled once, for every site outside the plain RK4 steps (each
    inlined copy of _rhs is typed and compiled again; the plain steps keep theirs, they are the
    hot loop)."""
    return _rhs(W, zr, dr, P, n, t, F, mode, acc, tmark, tprev, qv, hp)


@njit(cache=True, error_model="numpy")
def _control(W, zr, sig, P, n, mode):
    """Control u(t) of row ``zr`` (for the record)."""
    ok = _o_ctrl(n)
    return control(sig, W[zr, n + E_V], mode, -1.0, P[ok + C_M], P[ok + C_EPS], P[ok + C_K1], P[ok + C_RHO])


@njit(cache=True, error_model="numpy")
def _coefficients3(P):
    """A (9), Bu (3), Bf (3), C (3), M, eps, k1, rho, k2 of a 3-state loop as a tuple (indices
    ``layout.T_*``): scalars the compiler keeps in registers, where array reads must be reloaded after
    every store (it cannot prove that the work and parameter arrays do not alias)."""
    ok = _o_ctrl(3)
    ob, of, oc = _o_bu(3), _o_bf(3), _o_c(3)
    return (P[0], P[1], P[2], P[3], P[4], P[5], P[6], P[7], P[8], P[ob], P[ob + 1], P[ob + 2],
            P[of], P[of + 1], P[of + 2], P[oc], P[oc + 1], P[oc + 2], P[ok + C_M], P[ok + C_EPS], P[ok + C_K1],
            P[ok + C_RHO], P[ok + C_K2])


@njit(cache=True, error_model="numpy", inline="always")
def _sigma3(x0, x1, x2, cf):
    """sigma of a 3-state loop, summed as :func:`_rhs` sums it."""
    return cf[T_C] * x0 + cf[T_C + 1] * x1 + cf[T_C + 2] * x2


@njit(cache=True, error_model="numpy")
def _field3(x0, x1, x2, v, F, mode, qv, cf):
    """:func:`_rhs` of a 3-state loop on scalars (cf: :func:`_coefficients3`), the same
    floating-point operations in the same order: (dx0, dx1, dx2, dv, sigma, dsigma)."""
    sig = _sigma3(x0, x1, x2, cf)
    u = control(sig, v, mode, qv, cf[T_M], cf[T_EPS], cf[T_K1], cf[T_RHO])
    d0 = cf[T_A] * x0 + cf[T_A + 1] * x1 + cf[T_A + 2] * x2 + cf[T_BU] * u + cf[T_BF] * F
    d1 = cf[T_A + 3] * x0 + cf[T_A + 4] * x1 + cf[T_A + 5] * x2 + cf[T_BU + 1] * u + cf[T_BF + 1] * F
    d2 = cf[T_A + 6] * x0 + cf[T_A + 7] * x1 + cf[T_A + 8] * x2 + cf[T_BU + 2] * u + cf[T_BF + 2] * F
    dsig = cf[T_C] * d0 + cf[T_C + 1] * d1 + cf[T_C + 2] * d2
    return d0, d1, d2, integrator_rate(mode, cf[T_K2]), sig, dsig

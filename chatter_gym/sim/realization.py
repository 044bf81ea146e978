r"""State-space realisation of a :class:`~chatter_gym.params.Loop`.

The loop ``u -> Ga(s) -> (+F) -> G(s) -> sigma`` is realised as

.. math::

    \dot X = A X + B_u u + B_F F, \quad \sigma = C X, \quad \bar u = C_u X + D_u u,

with :math:`X = [x_a; x_p]` (actuator states, then plant states), each block in controllable
canonical form (``scipy.signal.tf2ss``) and the whole balanced by a diagonal similarity
(``scipy.linalg.matrix_balance``): the companion form of :math:`(\mu s+1)^2` has entries
:math:`1/\mu^2`, and balancing keeps the state components of comparable size.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import linalg

from ..params import Loop

__all__ = ["Realization", "realize", "observability"]


@dataclass(frozen=True)
class Realization:
    A: np.ndarray
    Bu: np.ndarray
    Bf: np.ndarray
    C: np.ndarray
    Cu: np.ndarray
    Du: float
    n_actuator: int
    n_plant: int
    T: np.ndarray  # balancing similarity: X_balanced = T^{-1} X_canonical

    @property
    def n(self) -> int:
        return self.A.shape[0]

    def state_from_sigma(self, sigma0: float) -> np.ndarray:
        """Actuator at rest, plant state of least norm with output ``sigma0``.

        ``T`` is diagonal (powers of 2), so for a one-state plant (paper 000's, every env reset's)
        ``T^{-1}`` is one division: the bits of ``np.linalg.solve(T, x)`` (tested) without LAPACK's
        per-call cost."""
        na = self.n_actuator
        if self.n_plant == 1 and sigma0 != 0.0 and math.isfinite(sigma0) and self.C.item(na) != 0.0:
            s = self.T.item(na, na)
            c = self.C.item(na) * (1.0 / s) + 0.0
            return np.array([0.0] * na + [c * sigma0 / (c * c) / s])
        # elsewhere LAPACK's own solve: its signs of zero follow its order of operations
        Cp = self.C_canonical[na:]
        x = np.zeros(self.n)
        x[na:] = Cp * sigma0 / float(Cp @ Cp)
        return np.linalg.solve(self.T, x)

    def state_bounds(self, bound: float) -> np.ndarray:
        """The divergence bound of each balanced state component, then of ``v`` (a kernel state row):
        ``bound`` in canonical coordinates, ``bound / T_qq`` here.

        The balancing is a choice of arithmetic: its scales are powers of 2, so the kernel's numbers
        are the canonical ones with their exponents shifted and ``bound / T_qq`` is exact. It must not
        move the test, and it can be extreme: LAPACK's balancing scales a state whose row has no
        other entry than a tiny diagonal against that diagonal, by 2^-66 for 1/(s^2 + 1e-20 s),
        where the velocity is carried as 7e19 times itself; a bound of 1e12 on the balanced state
        ended that run at t = 0, while 1/s^2 (no entry, no scaling) ran."""
        # Python's float division overflows to inf (no test) for a bound near the largest float, as
        # numpy's does without a warning; a list, not np.append, for the cost of every env reset
        bound = float(bound)
        return np.array([bound / t for t in self.T.diagonal().tolist()] + [bound])

    @property
    def C_canonical(self) -> np.ndarray:
        """``C T^{-1}``: ``T`` is diagonal, so each entry is one product (the bits of ``C @ inv(T)``,
        whose sum of zeros turns -0.0 into +0.0, as ``+ 0.0`` does here)."""
        return self.C * (1.0 / np.diag(self.T)) + 0.0


def _ss(tf):
    """(A, B, C, D) of ``tf`` in controllable canonical form: :func:`_canonical`, else scipy's."""
    ss = _canonical(tf.num, tf.den)
    if ss is not None:
        return ss
    from scipy import signal  # only here, for the rare loop _canonical does not cover: a costly import

    A, B, C, D = signal.tf2ss(np.asarray(tf.num), np.asarray(tf.den))
    return (np.atleast_2d(A).astype(float), np.asarray(B, float).reshape(-1),
            np.asarray(C, float).reshape(-1), float(np.asarray(D).reshape(-1)[0]) if np.size(D) else 0.0)


def _canonical(num, den):
    """``scipy.signal.tf2ss`` of a SISO function of order >= 1, the same operations on the same
    numbers (so the same bits; tested), without its generic checks: every env reset realises a
    loop. ``None`` where scipy would trim a tiny leading numerator coefficient (with a warning)."""
    rows = _canonical_rows(num, den)
    if rows is None:
        return None
    a0, B, C, D = rows
    n = len(B)
    A = np.zeros((n, n))
    A[0] = a0
    A[np.arange(1, n), np.arange(n - 1)] = 1.0
    return A, np.array(B), np.array(C), D


def _canonical_rows(num, den):
    """:func:`_canonical` on Python floats (each operation the one numpy does element by element, so
    the same bits): (the first row of A, B, C, D), or None. The companion form's other rows are the
    shift (ones below the diagonal). On tiny arrays numpy's per-call cost, not the arithmetic, is the
    time of a realisation, which every env reset and every orbit pays."""
    K, M = len(den), len(num)
    if K < 2 or M > K or float(den[0]) == 0.0:
        return None
    d0 = float(den[0])
    num = [float(c) / d0 for c in num]  # scipy.signal.normalize
    den = [float(c) / d0 for c in den]
    if abs(num[0]) <= 1e-14:
        return None
    padded = [0.0] * (K - M) + num
    p0 = padded[0]
    B = [1.0] + [0.0] * (K - 2)
    return [-c for c in den[1:]], B, [padded[k] - p0 * den[k] for k in range(1, K)], p0


_GEBAL = linalg.get_lapack_funcs("gebal", (np.zeros((1, 1)),))


def _balancing(A: np.ndarray) -> np.ndarray:
    """The scaling of ``linalg.matrix_balance(A, permute=False, separate=True)``: its LAPACK call
    (xGEBAL, powers of 2) without the wrapper."""
    scale = _gebal_scale(A) if np.all(np.isfinite(A)) else None
    if scale is None:
        return linalg.matrix_balance(A, permute=False, separate=True)[1][0]  # raises its message
    return np.array(scale)


def _gebal_scale(A: np.ndarray):
    """xGEBAL's scaling of a finite ``A`` as a list (ones outside its lo..hi), or None if LAPACK refused it."""
    _, lo, hi, ps, info = _GEBAL(A, scale=1, permute=0, overwrite_a=0)
    if info < 0:
        return None
    ps = ps.tolist()
    return [float(ps[i]) if lo <= i <= hi else 1.0 for i in range(len(ps))]


def realize(loop: Loop) -> Realization:
    """The balanced realisation of ``loop`` (see the module docstring)."""
    act, plant = _canonical_rows(loop.actuator.num, loop.actuator.den), _canonical_rows(loop.plant.num, loop.plant.den)
    if act is None or plant is None:  # a static actuator, or a leading coefficient scipy trims
        return _realize_arrays(loop)
    aa, Ba, Ca, Da = act
    ap, Bp, Cp, _ = plant
    na, np_ = len(Ba), len(Bp)
    n = na + np_
    # the rows of A, Bu, Bf, C, Cu as _realize_arrays assembles them (np.outer's products, zeros elsewhere)
    A = [[0.0] * n for _ in range(n)]
    A[0][:na] = aa
    for i in range(1, na):
        A[i][i - 1] = 1.0
    for i in range(np_):
        A[na + i][:na] = [Bp[i] * c for c in Ca]
    A[na][na:] = ap
    for i in range(1, np_):
        A[na + i][na + i - 1] = 1.0
    Bu = Ba + [b * Da for b in Bp]
    Bf = [0.0] * na + Bp
    C = [0.0] * na + Cp
    Cu = Ca + [0.0] * np_
    if not all(math.isfinite(x) for row in A for x in row):
        return _realize_arrays(loop)  # matrix_balance's own error
    scale = _gebal_scale(np.array(A))
    if scale is None:
        return _realize_arrays(loop)
    inv = [1.0 / s for s in scale]
    # Ti @ A @ T etc. with T = diag(scale): each entry's one nonzero product, in matmul's order; a zero
    # entry is +0.0, as matmul's sum of zeros gives (x + 0.0 maps -0.0 to +0.0 and nothing else)
    Ab = np.array([[inv[i] * A[i][j] * scale[j] + 0.0 for j in range(n)] for i in range(n)])
    return Realization(Ab, np.array([inv[i] * Bu[i] + 0.0 for i in range(n)]),
                       np.array([inv[i] * Bf[i] + 0.0 for i in range(n)]),
                       np.array([C[j] * scale[j] + 0.0 for j in range(n)]),
                       np.array([Cu[j] * scale[j] + 0.0 for j in range(n)]), Da, na, np_,
                       np.array([[scale[i] if i == j else 0.0 for j in range(n)] for i in range(n)]))


def _realize_arrays(loop: Loop) -> Realization:
    """:func:`realize` with numpy arrays throughout, for any loop (also a static actuator, or a
    function whose tiny leading coefficient scipy trims): the reference the fast path is tested against."""
    Aa, Ba, Ca, Da = _ss(loop.actuator)
    Ap, Bp, Cp, Dp = _ss(loop.plant)
    na = Ba.size if loop.actuator.order > 0 else 0
    np_ = Bp.size
    n = na + np_
    A = np.zeros((n, n))
    Bu = np.zeros(n)
    Bf = np.zeros(n)
    C = np.zeros(n)
    Cu = np.zeros(n)
    if na:
        A[:na, :na] = Aa.reshape(na, na)
        A[na:, :na] = np.outer(Bp, Ca)
        Bu[:na] = Ba
        Cu[:na] = Ca
    A[na:, na:] = Ap.reshape(np_, np_)
    Bu[na:] = Bp * Da
    Bf[na:] = Bp
    C[na:] = Cp
    scale = _balancing(A)
    T = np.diag(scale)
    Ti = np.diag(1.0 / scale)
    return Realization(Ti @ A @ T, Ti @ Bu, Ti @ Bf, C @ T, Cu @ T, Da, na, np_, T)


def observability(C: np.ndarray, A: np.ndarray) -> np.ndarray:
    """[C; CA; ...; CA^{n-1}] (each row from the previous one: C A A, not C A^2).

    ``C`` of shape ``(..., n)`` and ``A`` of shape ``(..., n, n)``: a stack of loops gives the stack
    of their matrices, each the numbers of its own call (one matmul per row and loop; tested)."""
    C, A = np.asarray(C, dtype=float), np.asarray(A, dtype=float)
    rows = [C]
    for _ in range(C.shape[-1] - 1):
        rows.append(np.matmul(rows[-1][..., None, :], A)[..., 0, :])
    return np.stack(rows, axis=-2)

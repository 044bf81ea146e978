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
        """Actuator at rest, plant state of least norm with output ``sigma0``."""
        Cp = self.C_canonical[self.n_actuator:]
        x = np.zeros(self.n)
        x[self.n_actuator:] = Cp * sigma0 / float(Cp @ Cp)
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
        with np.errstate(over="ignore"):  # a bound of inf (no test) for a bound near the largest float
            return np.append(bound / np.diag(self.T), bound)

    @property
    def C_canonical(self) -> np.ndarray:
        return self.C @ np.linalg.inv(self.T)


def _ss(tf):
    fast = _canonical(tf.num, tf.den)
    if fast is not None:
        return fast
    from scipy import signal  # only here, for the rare loop _canonical does not cover: a costly import

    A, B, C, D = signal.tf2ss(np.asarray(tf.num), np.asarray(tf.den))
    return (np.atleast_2d(A).astype(float), np.asarray(B, float).reshape(-1),
            np.asarray(C, float).reshape(-1), float(np.asarray(D).reshape(-1)[0]) if np.size(D) else 0.0)


def _canonical(num, den):
    """``scipy.signal.tf2ss`` of a SISO function of order >= 1, the same operations on the same
    numbers (so the same bits; tested), without its generic checks: every env reset realises a
    loop. ``None`` where scipy would trim a tiny leading numerator coefficient (with a warning)."""
    num = np.asarray(num, dtype=float)
    den = np.asarray(den, dtype=float)
    K, M = den.size, num.size
    if K < 2 or M > K or den[0] == 0.0:
        return None
    num, den = num / den[0], den / den[0]  # scipy.signal.normalize
    if abs(num[0]) <= 1e-14:
        return None
    padded = np.zeros(K)
    padded[K - M:] = num
    A = np.zeros((K - 1, K - 1))
    A[0] = -den[1:]
    A[np.arange(1, K - 1), np.arange(K - 2)] = 1.0
    B = np.zeros(K - 1)
    B[0] = 1.0
    return A, B, padded[1:] - padded[0] * den[1:], float(padded[0])


_GEBAL = linalg.get_lapack_funcs("gebal", (np.zeros((1, 1)),))


def _balancing(A: np.ndarray) -> np.ndarray:
    """The scaling of ``linalg.matrix_balance(A, permute=False, separate=True)``: its LAPACK call
    (xGEBAL, powers of 2) without the wrapper."""
    if not np.all(np.isfinite(A)):
        return linalg.matrix_balance(A, permute=False, separate=True)[1][0]  # raises its message
    _, lo, hi, ps, info = _GEBAL(A, scale=1, permute=0, overwrite_a=0)
    if info < 0:
        return linalg.matrix_balance(A, permute=False, separate=True)[1][0]
    scale = np.ones_like(ps, dtype=float)
    scale[lo:hi + 1] = ps[lo:hi + 1]
    return scale


def realize(loop: Loop) -> Realization:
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
    """[C; CA; ...; CA^{n-1}] (each row from the previous one: C A A, not C A^2)."""
    rows = [C]
    for _ in range(C.size - 1):
        rows.append(rows[-1] @ A)
    return np.stack(rows)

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
from scipy import linalg, signal

from ..params import Loop

__all__ = ["Realization", "realize"]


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

    @property
    def C_canonical(self) -> np.ndarray:
        return self.C @ np.linalg.inv(self.T)


def _ss(tf):
    A, B, C, D = signal.tf2ss(np.asarray(tf.num), np.asarray(tf.den))
    return (np.atleast_2d(A).astype(float), np.asarray(B, float).reshape(-1),
            np.asarray(C, float).reshape(-1), float(np.asarray(D).reshape(-1)[0]) if np.size(D) else 0.0)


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
    _, (scale, _perm) = linalg.matrix_balance(A, permute=False, separate=True)
    T = np.diag(scale)
    Ti = np.diag(1.0 / scale)
    return Realization(Ti @ A @ T, Ti @ Bu, Ti @ Bf, C @ T, Cu @ T, Da, na, np_, T)

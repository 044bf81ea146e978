r"""The Floquet multipliers of a shooting Jacobian, in numba, so that the compiled levels
(:mod:`.phase_lock`) take them inside their call; apart from the Python shooting, so that its edits do
not recompile them.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ...hb.dense import dot, matmul


@njit(cache=True, error_model="numpy")
def eigvals_across(D, f):
    r"""The eigenvalues of :math:`Q^\top D Q` with :math:`Q` an orthonormal basis of
    :math:`f^\perp` (the columns after the first of the Householder reflection that maps
    :math:`f/|f|` to a multiple of :math:`e_1`): the map :math:`D` induces on
    :math:`\mathbb{R}^d/\mathrm{span}(f)` where :math:`Df = f`; any other orthonormal basis of
    :math:`f^\perp` gives a similar matrix, so the same eigenvalues."""
    d = f.shape[0]
    w = f / math.sqrt(dot(f, f))
    w[0] += 1.0 if w[0] >= 0.0 else -1.0
    beta = 2.0 / dot(w, w)
    Q = np.empty((d, d - 1))
    for i in range(d):
        for j in range(1, d):
            Q[i, j - 1] = (1.0 if i == j else 0.0) - beta * w[i] * w[j]
    M = matmul(Q.T.copy(), matmul(D, Q))
    return np.linalg.eigvals(M.astype(np.complex128))


@njit(cache=True, error_model="numpy")
def floquet(J, symmetric):
    r"""Non-trivial multipliers from the shooting Jacobian: ``(multipliers, half_period_multipliers)``,
    largest first (a stable sort: a complex pair keeps its order).

    Full period: eigenvalues of :math:`Q^\top D Q` (:mod:`chatter_gym.orbits._shooting`'s docstring);
    symmetric orbits: those of the half-period map, whose squares are the full-period ones (``half`` is
    empty for ``symmetric=False``).
    """
    d = J.shape[0]
    D = (np.eye(d) - J[:, :d]) if symmetric else (np.eye(d) + J[:, :d])
    lam = eigvals_across(D, np.ascontiguousarray(J[:, -1]))
    lam = lam[np.argsort(-np.abs(lam), kind="mergesort")]
    if symmetric:
        return lam * lam, lam
    return lam, np.zeros(0, np.complex128)

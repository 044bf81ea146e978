"""Small dense linear algebra and the matrix exponential in numba, for the relay's closed form
(:mod:`.relay_orbit`) and the compiled shooting of :mod:`chatter_gym.orbits`.

The matrices there are (n + 1) x (n + 1) with n the loop's few states. At that size numpy's ``@``
and ``np.linalg.solve`` inside a jitted function cost a BLAS / LAPACK call each (mostly checks and
copies); plain loops are several times faster for a 4 x 4 product, so one relay orbit is a few small
exponentials in one call.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["dot", "expm_apply", "expm_pade6", "matmul", "matvec", "norm1", "solve"]


@njit(cache=True, error_model="numpy")
def dot(x, y):
    """x @ y of two vectors (the first len(x) entries of y)."""
    s = 0.0
    for i in range(x.shape[0]):
        s += x[i] * y[i]
    return s


@njit(cache=True, error_model="numpy")
def matmul(X, Y):
    """X @ Y."""
    n, m, p = X.shape[0], X.shape[1], Y.shape[1]
    out = np.zeros((n, p))
    for i in range(n):
        for k in range(m):
            x = X[i, k]
            for j in range(p):
                out[i, j] += x * Y[k, j]
    return out


@njit(cache=True, error_model="numpy")
def matvec(X, y):
    """X @ y (the first X.shape[1] entries of y)."""
    n, m = X.shape
    out = np.zeros(n)
    for i in range(n):
        s = 0.0
        for k in range(m):
            s += X[i, k] * y[k]
        out[i] = s
    return out


@njit(cache=True, error_model="numpy")
def solve(K, R):
    """K^-1 R for a square K and R of shape (n, p), by Gaussian elimination with partial pivoting
    (a singular K gives inf or NaN, which the callers test for)."""
    n, p = R.shape
    a = K.copy()
    x = R.copy()
    for c in range(n):
        piv, best = c, abs(a[c, c])
        for r in range(c + 1, n):
            if abs(a[r, c]) > best:
                piv, best = r, abs(a[r, c])
        if piv != c:
            for j in range(n):
                a[c, j], a[piv, j] = a[piv, j], a[c, j]
            for j in range(p):
                x[c, j], x[piv, j] = x[piv, j], x[c, j]
        d = a[c, c]
        for r in range(c + 1, n):
            f = a[r, c] / d
            if f != 0.0:
                for j in range(c, n):
                    a[r, j] -= f * a[c, j]
                for j in range(p):
                    x[r, j] -= f * x[c, j]
    for c in range(n - 1, -1, -1):
        d = a[c, c]
        for j in range(p):
            s = x[c, j]
            for k in range(c + 1, n):
                s -= a[c, k] * x[k, j]
            x[c, j] = s / d
    return x


@njit(cache=True, error_model="numpy")
def norm1(A):
    """The 1-norm of a square matrix: its largest column sum of moduli."""
    n = A.shape[0]
    norm = 0.0
    for j in range(n):
        c = 0.0
        for i in range(n):
            c += abs(A[i, j])
        norm = max(norm, c)
    return norm


_PADE6 = np.array([1.0, 1.0 / 2, 5.0 / 44, 1.0 / 66, 1.0 / 792, 1.0 / 15840, 1.0 / 665280])


@njit(cache=True, error_model="numpy")
def expm_pade6(A):
    """e^A by the (6, 6) Padé approximant of A / 2^s, ||A / 2^s||_1 <= 1/2, squared s times."""
    n = A.shape[0]
    norm = norm1(A)
    s = 0 if norm <= 0.5 else int(math.ceil(math.log2(norm / 0.5)))
    X = A / 2.0 ** s
    # N(X) = V + U, D(X) = V - U with V the even terms and U the odd ones: four products, not twelve
    X2 = matmul(X, X)
    X4 = matmul(X2, X2)
    X6 = matmul(X4, X2)
    V = _PADE6[2] * X2 + _PADE6[4] * X4 + _PADE6[6] * X6
    Uo = _PADE6[3] * X2 + _PADE6[5] * X4
    for i in range(n):
        V[i, i] += _PADE6[0]
        Uo[i, i] += _PADE6[1]
    U = matmul(X, Uo)
    P = V + U
    Q = V - U
    E = solve(Q, P)
    for _ in range(s):
        E = matmul(E, E)
    return E


@njit(cache=True, error_model="numpy")
def expm_apply(aug, z, t):
    """e^(aug t) z by its Taylor series where ||aug t||_1 <= 1/2 (within a grid step of the
    amplitude's search; terms until they no longer change the sum), else by the Padé exponential."""
    n = aug.shape[0]
    if norm1(aug) * abs(t) > 0.5:
        return matvec(expm_pade6(aug * t), z)
    out = z.copy()
    term = z.copy()
    for k in range(1, 40):
        term = matvec(aug, term) * (t / k)
        big, small = 0.0, 0.0
        for i in range(n):
            out[i] += term[i]
            big = max(big, abs(out[i]))
            small = max(small, abs(term[i]))
        if small <= 1e-17 * big:
            break
    return out

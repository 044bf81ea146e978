"""Polynomial helpers of the harmonic-balance solver (coefficients highest power first)."""

from __future__ import annotations

import numpy as np

__all__ = ["jw_parts", "padd", "positive_roots"]


def jw_parts(p, w0):
    """Real and imaginary parts of p(j w0 x) as polynomials in x (highest power first)."""
    a = np.asarray(p, dtype=float)[::-1]
    k = np.arange(a.size)
    c = a * w0 ** k
    re = np.where(k % 4 == 0, c, np.where(k % 4 == 2, -c, 0.0))
    im = np.where(k % 4 == 1, c, np.where(k % 4 == 3, -c, 0.0))
    return re[::-1], im[::-1]


def padd(a, b):
    """Sum of two polynomials (highest power first) of possibly different lengths."""
    a, b = (a, b) if len(a) >= len(b) else (b, a)
    out = np.array(a, dtype=float)
    out[len(a) - len(b):] += b
    return out


def positive_roots(p) -> list[float]:
    p = np.asarray(p, dtype=float)
    nz = np.flatnonzero(p)
    if nz.size <= 1:
        return []
    p = p[nz[0]:nz[-1] + 1]  # drop leading zeros and the roots at x = 0
    p = p / np.max(np.abs(p))
    r = np.roots(p)
    # loose imaginary tolerance: a double root splits into a pair ~sqrt(eps) off the axis; every
    # candidate is verified by the Newton polish, so a loose filter can only add, never lose
    keep = (r.real > 0) & (np.abs(r.imag) <= 1e-5 * np.abs(r))
    return sorted(float(x) for x in r.real[keep])

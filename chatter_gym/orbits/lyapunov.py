r"""Largest Lyapunov exponent by Benettin's method over any flow-map callable, and the reference
chaotic system (Lorenz) it is checked on.

A flow map advances a batch of states by a fixed time :math:`\tau`: ``flow(X) -> X`` with ``X (K, d)``.
Two copies are advanced together - the reference and one at distance :math:`d_0` - and after each
map the distance is measured (weighted norm; weight 0 for discrete components such as a controller
mode, which are copied from the reference) and reset to :math:`d_0` along the current separation:

.. math:: \lambda = \frac{1}{n\tau}\sum_{k=1}^{n}\ln\frac{\|\delta_k\|}{d_0}.

The error bar is the standard error of the means of ``blocks`` consecutive blocks of the
iterations (after ``transient`` discarded ones), which is honest for a correlated series when the
blocks are long against the correlation time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..hb.results import _json

__all__ = ["LyapunovEstimate", "largest_lyapunov", "lorenz_map", "LORENZ_EXPONENT"]

#: Largest exponent of Lorenz (sigma=10, rho=28, beta=8/3): 0.9056 (Sprott, *Chaos and Time-Series
#: Analysis*, 2003, Table A.1). A check for the estimator, never a value it returns.
LORENZ_EXPONENT = 0.9056


@dataclass(frozen=True)
class LyapunovEstimate:
    """``exponent`` (per unit time) with its ``error`` (standard error of the block means)."""

    exponent: float
    error: float
    block_exponents: tuple
    iterations: int
    tau: float

    def to_dict(self) -> dict:
        return _json({"exponent": self.exponent, "error": self.error, "iterations": self.iterations,
                      "tau": self.tau, "block_exponents": list(self.block_exponents)})


def largest_lyapunov(flow, x0, tau: float, iterations: int, *, d0: float = 1e-8, transient: int = 0,
                     blocks: int = 10, weights=None, seed: int = 0) -> LyapunovEstimate:
    """Benettin estimate of the largest exponent of ``flow`` (time ``tau`` per call) from ``x0``.

    ``d0`` is relative to the weighted norm of ``x0``; ``weights`` (default all 1) weight the
    components in the norm: give 0 to discrete components (never perturbed, copied from the reference).
    """
    x = np.array(x0, dtype=float)
    d = x.size
    w = np.ones(d) if weights is None else np.asarray(weights, dtype=float)
    if iterations < blocks or blocks < 2:
        raise ValueError(f"iterations must be >= blocks >= 2, got iterations={iterations}, blocks={blocks}")
    if not (tau > 0 and d0 > 0):
        raise ValueError("tau and d0 must be > 0")
    scale = max(float(np.linalg.norm(w * x)), 1e-300)
    dist0 = d0 * scale
    e = np.random.default_rng(seed).standard_normal(d) * (w > 0)
    y = x + dist0 * e / np.linalg.norm(w * e)
    logs = np.empty(iterations)
    for k in range(transient + iterations):
        X = flow(np.stack([x, y]))
        x, y = X[0], X[1]
        delta = w * (y - x)
        dist = float(np.linalg.norm(delta))
        if not (dist > 0 and math.isfinite(dist)):
            raise FloatingPointError("the two copies coincide or diverged: change d0 or tau")
        if k >= transient:
            logs[k - transient] = math.log(dist / dist0)
        y = np.where(w > 0, x + (y - x) * (dist0 / dist), x)
    per_block = np.array([b.mean() / tau for b in np.array_split(logs, blocks)])
    return LyapunovEstimate(float(logs.mean() / tau), float(per_block.std(ddof=1) / math.sqrt(blocks)),
                            tuple(float(v) for v in per_block), int(iterations), float(tau))


@njit(cache=True)
def _lorenz_rk4(X, tau, steps, s, r, b):
    h = tau / steps
    out = X.copy()
    for i in range(out.shape[0]):
        x, y, z = out[i, 0], out[i, 1], out[i, 2]
        for _ in range(steps):
            k1x, k1y, k1z = s * (y - x), x * (r - z) - y, x * y - b * z
            x2, y2, z2 = x + 0.5 * h * k1x, y + 0.5 * h * k1y, z + 0.5 * h * k1z
            k2x, k2y, k2z = s * (y2 - x2), x2 * (r - z2) - y2, x2 * y2 - b * z2
            x3, y3, z3 = x + 0.5 * h * k2x, y + 0.5 * h * k2y, z + 0.5 * h * k2z
            k3x, k3y, k3z = s * (y3 - x3), x3 * (r - z3) - y3, x3 * y3 - b * z3
            x4, y4, z4 = x + h * k3x, y + h * k3y, z + h * k3z
            k4x, k4y, k4z = s * (y4 - x4), x4 * (r - z4) - y4, x4 * y4 - b * z4
            x += h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x)
            y += h / 6 * (k1y + 2 * k2y + 2 * k3y + k4y)
            z += h / 6 * (k1z + 2 * k2z + 2 * k3z + k4z)
        out[i, 0], out[i, 1], out[i, 2] = x, y, z
    return out


def lorenz_map(tau: float = 0.5, dt: float = 0.005, sigma: float = 10.0, rho: float = 28.0,
               beta: float = 8.0 / 3.0):
    """Flow map of the Lorenz system over ``tau`` (RK4, step ``dt``): the estimator's chaotic reference."""
    steps = max(1, int(round(tau / dt)))
    return lambda X: _lorenz_rk4(np.ascontiguousarray(X, dtype=float), tau, steps, sigma, rho, beta)

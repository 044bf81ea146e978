r"""The 0-1 test for chaos (Gottwald & Melbourne, SIAM J. Appl. Dyn. Syst. 8, 2009, the
correlation method), a second, independent verdict beside the Lyapunov exponent.

For an observable :math:`\phi_j` and a frequency :math:`c`, the translation variables
:math:`p_n = \sum_{j\le n}\phi_j\cos jc`, :math:`q_n = \sum_{j\le n}\phi_j\sin jc` are bounded for a
regular (periodic or quasi-periodic) series and behave like a Brownian motion for a chaotic one. The
mean square displacement, with its oscillating part removed,

.. math:: D_c(n) = \frac{1}{N-n}\sum_{j=1}^{N-n}\left[(p_{j+n}-p_j)^2 + (q_{j+n}-q_j)^2\right]
          - \bar\phi^2\,\frac{1-\cos nc}{1-\cos c},

grows linearly in :math:`n` for chaos and stays bounded otherwise. :math:`K_c` is the correlation of
:math:`D_c(n)` with :math:`n` (:math:`n \le N/10`); :math:`K` is the median over random
:math:`c \in (\pi/5, 4\pi/5)`: near 1 for chaos, near 0 for regular dynamics.

It needs a long series: on the period-5 lock of 000 Table IV's FOSMC cell, K = 0.96, 0.20 and 0.04
from 100, 200 and 400 stroboscopic points (``n <= N/10`` then spans only two periods at N = 100).
"""

from __future__ import annotations

import numpy as np

__all__ = ["zero_one_test"]


def zero_one_test(phi, n_c: int = 100, seed: int = 0) -> float:
    """Median K over ``n_c`` random frequencies (module docstring) of the series ``phi``."""
    phi = np.asarray(phi, dtype=float).ravel()
    N = phi.size
    if N < 100 or not np.all(np.isfinite(phi)):
        raise ValueError(f"phi must be at least 100 finite values, got {N}")
    if np.ptp(phi) <= 1e-9 * max(float(np.max(np.abs(phi))), 1e-300):
        return 0.0  # a constant series (a period-1 lock) is regular; D would be round-off only
    ncut = N // 10
    n = np.arange(1, ncut + 1)
    j = np.arange(1, N + 1)
    mean2 = phi.mean() ** 2
    Ks = []
    for c in np.random.default_rng(seed).uniform(np.pi / 5, 4 * np.pi / 5, n_c):
        p, q = np.cumsum(phi * np.cos(j * c)), np.cumsum(phi * np.sin(j * c))
        M = np.array([np.mean((p[k:] - p[:-k]) ** 2 + (q[k:] - q[:-k]) ** 2) for k in n])
        D = M - mean2 * (1 - np.cos(n * c)) / (1 - np.cos(c))
        Ks.append(np.corrcoef(n, D)[0, 1] if np.std(D) > 0 else 0.0)
    return float(np.median(Ks))

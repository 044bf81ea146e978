r"""Operating conditions of ``Chattering-v0``: log-uniform sampling at reset and optional drift.

A condition is the actuator time constant :math:`\mu` and the disturbance
:math:`F = \alpha\sin(\Omega t + \phi)`; the designer's bounds are :math:`\delta = \alpha`,
:math:`\Delta = \alpha\Omega` (000 eq. 2).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..params import check_finite, check_positive
from .spaces import check_range

__all__ = ["CONDITION_KEYS", "ConditionSampler", "DEFAULT_RANGES"]

CONDITION_KEYS = ("mu", "alpha", "Omega")
DEFAULT_RANGES = {"mu": (1e-3, 1e-1), "alpha": (0.5, 2.0), "Omega": (1.0, 100.0)}
RESET_OPTIONS = CONDITION_KEYS + ("phase", "sigma0")


@dataclass(frozen=True)
class ConditionSampler:
    """Draws conditions log-uniformly from ``ranges`` and lets them drift.

    Parameters
    ----------
    mu_range, alpha_range, Omega_range : (lo, hi), 0 < lo <= hi
    drift : float >= 0
        Standard deviation, per decision step, of the Gaussian random walk of
        :math:`\\ln\\mu, \\ln\\alpha, \\ln\\Omega` (0: no drift). The walk is reflected at the range
        edges, so a drifting condition stays inside its range.
    """

    mu_range: tuple[float, float] = DEFAULT_RANGES["mu"]
    alpha_range: tuple[float, float] = DEFAULT_RANGES["alpha"]
    Omega_range: tuple[float, float] = DEFAULT_RANGES["Omega"]
    drift: float = 0.0

    def __post_init__(self) -> None:
        for k in CONDITION_KEYS:
            object.__setattr__(self, f"{k}_range", check_range(f"{k}_range", getattr(self, f"{k}_range")))
        object.__setattr__(self, "drift", check_positive("drift", self.drift, allow_zero=True))

    def range(self, key: str) -> tuple[float, float]:
        return getattr(self, f"{key}_range")

    def sample(self, rng: np.random.Generator, options: dict | None = None) -> dict[str, float]:
        """One reset draw: mu, alpha, Omega, phase in [0, 2 pi), and sigma0 as a multiple
        ``s`` in +-[0.5, 2] of the reference amplitude (``sigma0_factor``), then ``options``.

        Every random number is drawn whatever the options, so that pinning a condition does not
        shift the random stream of the others (seeded runs stay comparable)."""
        c = {}
        for k in CONDITION_KEYS:
            lo, hi = self.range(k)
            c[k] = float(math.exp(rng.uniform(math.log(lo), math.log(hi))))
        c["phase"] = float(rng.uniform(0.0, 2 * math.pi))
        c["sigma0_factor"] = float(rng.uniform(0.5, 2.0) * (1.0 if rng.random() < 0.5 else -1.0))
        if options is not None and not isinstance(options, Mapping):
            raise ValueError(f"options must be a dict of {RESET_OPTIONS} (or None), got {type(options).__name__} "
                             f"{options!r}")
        for k, v in (options or {}).items():
            if k not in RESET_OPTIONS:
                raise ValueError(f"options: unknown key {k!r}; valid keys are {RESET_OPTIONS}")
            c[k] = check_finite(k, v) if k in ("phase", "sigma0") else check_positive(k, v)
        return c

    def drifted(self, rng: np.random.Generator, values: dict[str, float]) -> dict[str, float]:
        """The conditions after one decision step of drift (reflected random walk in log space)."""
        out = dict(values)
        for k in CONDITION_KEYS:
            lo, hi = (math.log(v) for v in self.range(k))
            x = math.log(values[k]) + self.drift * float(rng.standard_normal())
            if hi > lo:
                # reflect into [lo, hi]; a pinned value outside the range is walked back into it
                w = 2 * (hi - lo)
                y = (x - lo) % w
                x = lo + (y if y <= hi - lo else w - y)
            else:
                x = lo
            out[k] = math.exp(x)
        return out

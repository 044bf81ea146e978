"""Result objects of :mod:`chatter_gym.orbits` (frozen, JSON-ready, with ``.plot()``)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from ..hb.results import _json

__all__ = ["OrbitResult", "Bifurcation", "Branch"]


@dataclass(frozen=True)
class OrbitResult:
    r"""One periodic orbit of the nominal loop (see :func:`~chatter_gym.orbits.orbit`).

    ``multipliers``: the non-trivial Floquet multipliers of the full period (the eigenvalues of
    the Poincaré map's Jacobian on any section, :math:`\sigma = 0` included), largest modulus first;
    ``half_period_multipliers``: those of the half-period map of a symmetric orbit (their squares
    are ``multipliers``). ``state``/``mode``: the mid-arc point the shooting solved for, in the flow's
    reference coordinates (:mod:`chatter_gym.orbits.flow`); ``section_state``: the state where
    :math:`\sigma` rises through the marker level (0, or :math:`b`, :math:`\varepsilon`) at
    ``section_time`` after ``state``. ``error``: Richardson estimate of the relative error of each
    quantity (difference to the solve with half the steps, over 15 for the relay and 3 for STA and
    PFSM: :func:`~chatter_gym.orbits.levels.error_divisor`).
    """

    loop: Any
    controller: Any
    period: float
    amplitude: float
    power: float
    first_harmonic: float
    multipliers: tuple
    half_period_multipliers: tuple
    symmetric: bool
    state: tuple
    mode: int
    section_state: tuple | None
    section_time: float
    steps: int
    error: dict
    newton_iterations: int
    measured_period: float
    #: the trajectory over one period (a dict), or a callable that records it when first read
    recording: Any = field(default=None, repr=False, compare=False)

    @cached_property
    def trajectory(self) -> dict | None:
        """One period of the orbit from ``state``, every step: ``t``, ``sigma``, ``u``, ``ubar``."""
        return self.recording() if callable(self.recording) else self.recording

    @property
    def frequency(self) -> float:
        return 2 * math.pi / self.period

    @property
    def power_first_harmonic(self) -> float:
        r""":math:`A_1^2\omega^2/2` (000 eq. 10) with the orbit's exact first harmonic."""
        return 0.5 * self.first_harmonic ** 2 * self.frequency ** 2

    @property
    def spectral_radius(self) -> float:
        return float(max(abs(x) for x in self.multipliers)) if self.multipliers else 0.0

    @property
    def stable(self) -> bool:
        """Orbitally asymptotically stable: every non-trivial multiplier inside the unit circle."""
        return self.spectral_radius < 1.0

    def to_dict(self) -> dict:
        return _json({"period": self.period, "frequency": self.frequency, "amplitude": self.amplitude,
                      "power": self.power, "first_harmonic": self.first_harmonic,
                      "power_first_harmonic": self.power_first_harmonic,
                      "multipliers": list(self.multipliers),
                      "half_period_multipliers": list(self.half_period_multipliers),
                      "spectral_radius": self.spectral_radius, "stable": self.stable,
                      "symmetric": self.symmetric, "section_state": list(self.section_state or ()),
                      "steps": self.steps, "error": self.error, "newton_iterations": self.newton_iterations,
                      "controller": repr(self.controller),
                      "W": {"num": list(self.loop.W.num), "den": list(self.loop.W.den)}})

    def plot(self, axes=None):
        """Orbit in the phase plane (sigma, dsigma/dt) and the multipliers in the unit circle."""
        from .plot import plot_orbit

        return plot_orbit(self, axes)


@dataclass(frozen=True)
class Bifurcation:
    """A special point of a branch: ``kind`` is ``"fold"`` (the parameter turns back; a multiplier
    crosses +1), ``"branch-point"`` (+1 without a fold), ``"period-doubling"`` (crosses -1),
    ``"symmetry-breaking"`` (a symmetric orbit's half-period multiplier crosses -1: a pitchfork to
    two asymmetric orbits) or ``"neimark-sacker"`` (a complex pair crosses). ``parameter`` and
    ``period``: located on the branch (the multiplier at modulus 1, or dp/ds = 0 for a fold)."""

    kind: str
    parameter: float
    amplitude: float
    period: float
    index: int

    def to_dict(self) -> dict:
        return _json({"kind": self.kind, "parameter": self.parameter, "amplitude": self.amplitude,
                      "period": self.period, "index": self.index})


@dataclass(frozen=True)
class Branch:
    """A branch of periodic orbits traced by :func:`~chatter_gym.orbits.continuation`."""

    name: str
    parameter: np.ndarray
    period: np.ndarray
    amplitude: np.ndarray
    spectral_radius: np.ndarray
    multipliers: tuple
    bifurcations: tuple
    reason: str = ""

    @property
    def stable(self) -> np.ndarray:
        return self.spectral_radius < 1.0

    @property
    def frequency(self) -> np.ndarray:
        return 2 * np.pi / self.period

    def to_dict(self) -> dict:
        return _json({"parameter_name": self.name, "parameter": self.parameter.tolist(),
                      "period": self.period.tolist(), "frequency": self.frequency.tolist(),
                      "amplitude": self.amplitude.tolist(), "spectral_radius": self.spectral_radius.tolist(),
                      "stable": self.stable.tolist(), "multipliers": [list(m) for m in self.multipliers],
                      "bifurcations": [b.to_dict() for b in self.bifurcations], "reason": self.reason})

    def plot(self, ax=None, quantity: str = "amplitude"):
        """Branch diagram: ``quantity`` against the parameter, stable solid, unstable dashed."""
        from .plot import plot_branch

        return plot_branch(self, ax, quantity)

"""Result objects of :mod:`chatter_gym.orbits` (frozen, JSON-ready, with ``.plot()``).

The figures (``.plot()``, and ``ForcedDynamics.plot``) need the ``plot`` extra: matplotlib.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from ..hb.results import _json


@dataclass(frozen=True)
class OrbitResult:
    r"""One periodic orbit of the nominal loop (see :func:`~chatter_gym.orbits.orbit`).

    ``multipliers``: the non-trivial Floquet multipliers of the full period (the eigenvalues of
    the Poincaré map's Jacobian on any section, :math:`\sigma = 0` included), largest modulus first;
    ``half_period_multipliers``: those of the half-period map of a symmetric orbit (their squares
    are ``multipliers``). ``state``/``mode``: the mid-arc point the shooting solved for, in the flow's
    reference coordinates (:mod:`chatter_gym.orbits._shooting`); ``section_state``: the state where
    :math:`\sigma` rises through the marker level (0, or :math:`b`, :math:`\varepsilon`) at
    ``section_time`` after ``state``. ``error``: Richardson estimate of the relative error of each
    quantity (difference to the solve with half the steps, over 15 for the relay and 3 for STA and
    PFSM: :func:`~chatter_gym.orbits._levels.error_divisor`).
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

        return plot_branch(self, ax, quantity)


def _plt():
    try:
        import matplotlib.pyplot as plt
    except ImportError as e:  # pragma: no cover - the extra is missing
        raise ImportError("plotting needs matplotlib: pip install 'chatter-gym[plot]'") from e
    return plt


def plot_orbit(o, axes=None):
    """Left: the orbit in the phase plane (sigma, dsigma/dt); right: the multipliers and the unit circle."""
    plt = _plt()
    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(9, 4))
    a0, a1 = axes
    tr = o.trajectory
    if tr is not None:
        s = np.append(tr["sigma"], tr["sigma"][:1])
        t = np.append(tr["t"], tr["t"][-1] + (tr["t"][1] - tr["t"][0]))
        a0.plot(s, np.gradient(s, t), lw=1.2)
    a0.set_xlabel(r"$\sigma$")
    a0.set_ylabel(r"$\dot\sigma$")
    a0.set_title(f"T = {o.period:.6g}, sup|sigma| = {o.amplitude:.4g}")
    th = np.linspace(0, 2 * np.pi, 361)
    a1.plot(np.cos(th), np.sin(th), "k-", lw=0.8)
    m = np.array(o.multipliers, dtype=complex)
    a1.plot(m.real, m.imag, "o", color="C0" if o.stable else "C3")
    a1.set_aspect("equal")
    a1.set_xlabel("Re")
    a1.set_ylabel("Im")
    a1.set_title("Floquet multipliers (" + ("stable" if o.stable else "unstable") + ")")
    return axes


def plot_branch(b, ax=None, quantity: str = "amplitude", label: str | None = None, color=None):
    """``quantity`` along the branch: stable solid, unstable dashed; special points marked."""
    plt = _plt()
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 4))
    y = getattr(b, quantity)
    st = b.stable
    line = None
    for k in range(len(y) - 1):
        line, = ax.plot(b.parameter[k:k + 2], y[k:k + 2], "-" if st[k] and st[k + 1] else "--",
                        color=color or (line.get_color() if line is not None else None),
                        label=label if k == 0 else None)
    marks = {"fold": "s", "period-doubling": "^", "neimark-sacker": "D", "branch-point": "x"}
    for s in b.bifurcations:
        yv = s.amplitude if quantity == "amplitude" else np.interp(s.index - 0.5, np.arange(len(y)), y)
        ax.plot([s.parameter], [yv], marks.get(s.kind, "o"), color="k", label=s.kind)
    ax.set_xlabel(b.name)
    ax.set_ylabel(quantity)
    return ax


def plot_section(f, ax=None):
    """Stroboscopic section of the forced loop: sigma(k T_d) against the second coordinate
    (the STA integrator v if present, else the first actuator state)."""
    plt = _plt()
    if ax is None:
        _, ax = plt.subplots(figsize=(5, 4))
    S = np.asarray(f.section)
    n = f.sigma_index.size
    sig = S[:, :n] @ f.sigma_index
    other = S[:, n] if S.shape[1] - 1 > n else S[:, 0]
    ax.plot(sig, other, ".", ms=2)
    ax.ticklabel_format(useOffset=False)
    for vals, setlim in ((sig, ax.set_xlim), (other, ax.set_ylim)):
        c, spread = float(np.median(vals)), float(np.ptp(vals))
        if spread < 1e-6 * max(abs(c), 1e-300):  # a locked point: show it, not its round-off scatter
            w = 0.05 * max(abs(c), 1e-12)
            setlim(c - w, c + w)
    ax.set_xlabel(r"$\sigma(kT_d)$")
    ax.set_ylabel(r"$v(kT_d)$" if S.shape[1] - 1 > n else r"$x_1(kT_d)$")
    ax.set_title(f"{f.verdict}: lambda = {f.exponent:.3g} +- {f.error:.1g}")
    return ax

"""Result objects of the harmonic-balance solver and the exact relay orbit (JSON-ready)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from ..validation import jsonable as _json
from .plot import nyquist_plot

__all__ = ["PeriodicSolution", "HarmonicBalanceResult"]


@dataclass(frozen=True)
class PeriodicSolution:
    r"""One predicted periodic motion :math:`\sigma \approx A\sin\omega t`.

    ``power`` is :math:`P = A^2\omega^2/2` (000 eq. 10) for ``method="df"``, and the exact time
    average of :math:`\dot\sigma^2` for ``method="exact"`` (then ``extra`` also holds
    ``power_first_harmonic`` :math:`= A_1^2\omega^2/2`). ``stability_index`` is
    :math:`\mathrm{Re}\,d\Delta\sigma/d\Delta a` (stable if < 0) for ``"df"`` and the largest
    non-trivial Floquet multiplier modulus (stable if < 1) for ``"exact"``. ``residual`` is
    :math:`|N(A,\omega)W(j\omega)+1|` (``"df"``) or the periodicity residual (``"exact"``).
    ``loeb_stable``: Loeb's verdict, kept when ``stable`` has been replaced by the Floquet check of the
    exact orbit (:func:`chatter_gym.orbits.harmonic_balance_floquet`); else None.
    """

    amplitude: float
    frequency: float
    power: float
    stable: bool
    stability_index: float
    residual: float
    method: str = "df"
    extra: dict = field(default_factory=dict)
    loeb_stable: bool | None = None

    @property
    def period(self) -> float:
        return 2 * math.pi / self.frequency

    def to_dict(self) -> dict:
        d = {"amplitude": self.amplitude, "frequency": self.frequency, "power": self.power,
             "stable": bool(self.stable), "stability_index": self.stability_index,
             "residual": self.residual, "period": self.period, "method": self.method}
        if self.loeb_stable is not None:
            d["loeb_stable"] = bool(self.loeb_stable)
        d.update(self.extra)
        return _json(d)


@dataclass(frozen=True)
class HarmonicBalanceResult:
    """All periodic solutions found for one loop and one nonlinearity.

    ``reason`` explains an empty ``solutions`` (e.g. relative degree too low) and is ``""``
    otherwise. ``W`` is the linear part, ``nonlinearity`` the describing function (``"df"``) or the
    relay parameters (``"exact"``).
    """

    W: Any
    nonlinearity: Any
    method: str
    solutions: tuple[PeriodicSolution, ...]
    reason: str = ""

    @property
    def exists(self) -> bool:
        return len(self.solutions) > 0

    @property
    def stable_solutions(self) -> tuple[PeriodicSolution, ...]:
        return tuple(s for s in self.solutions if s.stable)

    def predicted(self) -> PeriodicSolution | None:
        """The chattering prediction: the stable solution of largest amplitude; if no solution is
        stable, the unstable one of largest amplitude (check its ``stable``); None if none."""
        cands = self.stable_solutions or self.solutions
        return max(cands, key=lambda s: s.amplitude) if cands else None

    def to_dict(self) -> dict:
        return _json({"method": self.method, "nonlinearity": repr(self.nonlinearity),
                      "W": {"num": list(self.W.num), "den": list(self.W.den)},
                      "exists": self.exists, "reason": self.reason,
                      "solutions": [s.to_dict() for s in self.solutions]})

    def plot(self, ax=None, **kwargs):
        """Nyquist plot of W(jw), the -1/N curves and the solutions (needs the ``plot`` extra)."""
        return nyquist_plot(self, ax=ax, **kwargs)

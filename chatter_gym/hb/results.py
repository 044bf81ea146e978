"""Result objects of the harmonic-balance solver and the exact relay orbit (JSON-ready)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from ..validation import jsonable as _json
from .plot import nyquist_plot

__all__ = ["PeriodicSolution", "HarmonicBalanceResult", "STABILITY_TESTS"]

#: The tests a ``stable`` flag can come from: Loeb's criterion on the describing function (the
#: solver's, 002 eq. 15) or the Floquet multipliers of the exact orbit.
STABILITY_TESTS = ("loeb", "floquet")


@dataclass(frozen=True)
class PeriodicSolution:
    r"""One predicted periodic motion :math:`\sigma \approx A\sin\omega t`.

    ``power`` is :math:`P = A^2\omega^2/2` (000 eq. 10) for ``method="df"``, and the exact time
    average of :math:`\dot\sigma^2` for ``method="exact"`` (then ``extra`` also holds
    ``power_first_harmonic`` :math:`= A_1^2\omega^2/2`). ``stability_index`` is
    :math:`\mathrm{Re}\,d\Delta\sigma/d\Delta a` (stable if < 0) for ``"df"`` and the largest
    non-trivial Floquet multiplier modulus (stable if < 1) for ``"exact"``. ``residual`` is
    :math:`|N(A,\omega)W(j\omega)+1|` (``"df"``) or the periodicity residual (``"exact"``).

    ``stable`` is the verdict of the test named by ``stability_test``: ``"loeb"`` (Loeb's criterion,
    the sign of ``stability_index``: every ``"df"`` solution of :func:`~chatter_gym.hb.harmonic_balance`)
    or ``"floquet"`` (the exact orbit's multipliers: every ``"exact"`` relay orbit, and a ``"df"``
    solution after :func:`chatter_gym.orbits.floquet_check`, ``chatter-gym hb --floquet``). Loeb's
    criterion sees only the amplitude of the assumed harmonic and can call an unstable cycle stable
    (python-control's ``H_multiple`` at :math:`\omega = 1.327`). ``loeb_stable`` is Loeb's verdict
    for every ``"df"`` solution (None for ``"exact"``), and ``stability_index`` stays Loeb's index
    after the Floquet check (the orbit's spectral radius is ``extra["floquet"]``). ``extra["boundary_distance"]``, on a solution
    within ``solver.EDGE_RTOL`` of an end :math:`\omega_b` of the admissible region, is
    :math:`|\omega/\omega_b - 1|`, which ``frequency`` cannot show below ~1e-16.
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
    stability_test: str = ""

    def __post_init__(self):
        test = self.stability_test or ("floquet" if self.method == "exact" else "loeb")
        if test not in STABILITY_TESTS:
            raise ValueError(f"stability_test must be one of {STABILITY_TESTS}, got {self.stability_test!r}")
        object.__setattr__(self, "stability_test", test)  # frozen: the default depends on method

    @property
    def period(self) -> float:
        return 2 * math.pi / self.frequency

    def to_dict(self) -> dict:
        d = {"amplitude": self.amplitude, "frequency": self.frequency, "power": self.power,
             "stable": bool(self.stable), "stability_index": self.stability_index,
             "stability_test": self.stability_test, "residual": self.residual, "period": self.period,
             "method": self.method}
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
        stable, the unstable one of largest amplitude (check its ``stable``); None if none. Stable by
        each solution's ``stability_test`` (Loeb's, unless the Floquet check has replaced it)."""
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

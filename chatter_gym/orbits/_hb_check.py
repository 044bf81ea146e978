r"""Floquet stability for harmonic-balance results: ``stable`` backed by the exact orbit.

Loeb's criterion (:func:`chatter_gym.hb.stability_index`) looks only at the perturbation of the
amplitude of the assumed harmonic; it misses the other modes of the loop (on python-control's
``H_multiple`` it calls the cycle at :math:`\omega = 1.327` stable, and a simulation started there
leaves it). Here each HB solution seeds :func:`~chatter_gym.orbits.orbit`; where Newton finds
the orbit near it, ``stable`` becomes the Floquet verdict (``stability_test = "floquet"``) and Loeb's
answer stays in ``loeb_stable``. For a relay (FOSMC without boundary layer) the orbit is the closed
form (``method="exact"``, no time steps, multipliers exact to rounding); for every other controller,
shooting from the HB solution.

Cost (``chatter-gym hb --floquet`` on python-control's ``H_multiple``, warm numba cache, 2 shared
cores): the check adds 0.6 s to the command's 1.3 s with ``Saturation(1, 1)`` (two cycles, shooting)
and 0.8 s with the ideal relay (three cycles, closed form). The first call after an installation
compiles the kernel instead (minutes on 2 cores, once).
"""

from __future__ import annotations

import dataclasses

from ..hb import IdealRelay, PowerFractionalDF, RelayWithHysteresis, Saturation, SuperTwistingDF
from ..hb.results import HarmonicBalanceResult
from ..hb.solver import harmonic_balance
from ..params import FirstOrderSMC, Loop, PowerFractional, SuperTwisting, TransferFunction
from ._orbit import orbit
from ._relay import is_relay
from ._shooting import NewtonFailed


#: An orbit belongs to an HB solution if its frequency is within this relative distance.
MATCH_RTOL = 0.2
#: A spectral radius within this of 1 decides nothing: the shooting's finite-difference multipliers
#: are accurate to ~1e-9 (``_shooting.DEFAULT_FD_STEP``). The STA's integrator mode at small k2 has
#: the multiplier ~1 - 4 k2 on paper 000's loop, computed as 1 + 4e-12 at k2 = 1e-49.
MARGINAL_ATOL = 1e-9


def controller_of(df):
    """The kernel controller whose describing function ``df`` is (None if the kernel has none)."""
    if isinstance(df, RelayWithHysteresis):
        return FirstOrderSMC(df.M, hysteresis=df.b)
    if isinstance(df, IdealRelay):
        return FirstOrderSMC(df.M)
    if isinstance(df, Saturation):
        return FirstOrderSMC(df.M, boundary_layer=df.eps)
    if isinstance(df, SuperTwistingDF):
        return SuperTwisting(df.k1, df.k2, df.rho)
    if isinstance(df, PowerFractionalDF):
        return PowerFractional(df.beta, df.rho)
    return None


def floquet_check(result: HarmonicBalanceResult, loop: Loop | None = None, **orbit_kwargs) -> HarmonicBalanceResult:
    """``result`` with each solution's ``stable`` from the Floquet multipliers of the exact orbit found
    from it (``stability_test = "floquet"``), ``loeb_stable`` Loeb's verdict, and ``extra["floquet"]``
    the orbit's summary (``found``, ``spectral_radius``, ...). Where no orbit was matched, or its
    spectral radius is within ``MARGINAL_ATOL`` of 1, ``extra["floquet"]["reason"]`` says so and
    ``stable`` stays what it was (``stability_test`` says which test decided it).
    ``orbit_kwargs`` go to :func:`~chatter_gym.orbits.orbit`."""
    ctrl = controller_of(result.nonlinearity) if not isinstance(result.nonlinearity, tuple) else None
    if loop is None:
        W = result.W if isinstance(result.W, TransferFunction) else TransferFunction.from_any(result.W)
        loop = Loop(W)
    if ctrl is not None and "method" not in orbit_kwargs:
        orbit_kwargs = {**orbit_kwargs, "method": "exact" if is_relay(ctrl) else "shooting"}
    sols = []
    for s in result.solutions:
        info: dict
        stable, test = s.stable, s.stability_test
        if ctrl is None:
            info = {"found": False, "reason": f"no kernel controller for {result.nonlinearity!r}"}
        else:
            try:
                o = orbit(loop, ctrl, guess=s, **orbit_kwargs)
                if abs(o.frequency / s.frequency - 1) <= MATCH_RTOL:
                    info = {"found": True, "frequency": o.frequency, "amplitude": o.amplitude,
                            "multipliers": list(o.multipliers), "spectral_radius": o.spectral_radius}
                    if abs(o.spectral_radius - 1) <= MARGINAL_ATOL:
                        info["reason"] = (f"spectral radius {o.spectral_radius:.15g} is within {MARGINAL_ATOL:g} "
                                          "of 1, the multipliers' accuracy: neutral to the Floquet test")
                    else:
                        stable, test = o.stable, "floquet"
                else:
                    info = {"found": False, "reason": f"Newton converged to another orbit (w = {o.frequency:.6g})"}
            except (NewtonFailed, ValueError) as e:  # the closed form raises ValueError when Newton fails
                info = {"found": False, "reason": str(e)}
        extra = dict(s.extra)
        extra["floquet"] = info
        loeb = s.loeb_stable if s.loeb_stable is not None or s.stability_test != "loeb" else s.stable
        sols.append(dataclasses.replace(s, stable=bool(stable), loeb_stable=loeb, stability_test=test, extra=extra))
    return dataclasses.replace(result, solutions=tuple(sols))


def harmonic_balance_floquet(loop: Loop, controller_or_df, method: str = "df", **kwargs) -> HarmonicBalanceResult:
    """:func:`~chatter_gym.hb.harmonic_balance` with each ``stable`` checked by :func:`floquet_check`
    (the HB package cannot call the shooting itself: the simulator it would run imports HB)."""
    return floquet_check(harmonic_balance(loop, controller_or_df, method, **kwargs), loop)

r"""What a simulation may cost and when its step resolves it: the up-front step budget and the
a-posteriori resolution check of :func:`~chatter_gym.sim.simulate`.

Budget (before anything runs)
-----------------------------
A run is a sequence of kernel calls; Python regains control (and Ctrl-C is honoured) only between
them. So no call may take more than :data:`MAX_STEPS_PER_CALL` steps (a few seconds on one
core): long lead-ins are split into calls of that size, and a
measurement window larger than that is refused. The whole run is estimated up front (``t_final /
dt``, or warm-up plus two windows without it) and refused beyond :data:`MAX_STEPS` unless
``force=True`` (``--force``); a convergence run that has spent the budget stops there, with
``steady = False`` (as at ``max_windows``).

Resolution (after the run)
--------------------------
The step is checked against what the run measured: :math:`T/h` steps per measured chattering
period :math:`T = 2\pi/\omega` must be at least :data:`MIN_STEPS_PER_PERIOD`, and :math:`\tau/h`
steps per fastest time scale :math:`\tau` (:func:`~chatter_gym.sim.stepsize.fastest_time_scale`)
at least :data:`MIN_STEPS_PER_TIME_SCALE` (a window with Zeno steps, a sliding mode, has no
period to resolve: :func:`resolution`). With the automatic step a run below either floor is
repeated with the step refined to :math:`T/` :data:`~chatter_gym.sim.stepsize.STEPS_PER_PERIOD`
(at most :data:`MAX_REFINEMENTS` times); with a step the user fixed, the result carries
``resolved = False`` and a warning says which step would resolve it.

A run that diverges within its first :data:`EARLY_DIVERGENCE_STEPS` steps grew by the divergence
bound (``1e12`` times its own scale) faster than any step that resolves the loop allows (at
:data:`~chatter_gym.sim.stepsize.STEPS_PER_TIME_CONSTANT` steps per time scale, 1e12 takes more
than 100 steps). Where the controller's own time scale from :math:`\sigma_0`
(:func:`~chatter_gym.sim.stepsize.controller_time_scale`: the STA's integral part on a lag of
1e49 s needs 3e24 s) is not resolved by the step, that divergence is the step's, not the loop's
(:func:`early_divergence_dt`): the automatic step is refined to resolve it (and the run is then
refused if the budget cannot hold it), a fixed one gives ``resolved = False`` and a warning.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import replace

from .stepsize import STEPS_PER_PERIOD, STEPS_PER_TIME_CONSTANT, controller_time_scale, fastest_time_scale

__all__ = ["MAX_STEPS", "MAX_STEPS_PER_CALL", "MIN_STEPS_PER_WINDOW", "MIN_STEPS_PER_PERIOD",
           "MIN_STEPS_PER_TIME_SCALE", "MAX_REFINEMENTS", "PROGRESS_MIN_STEPS", "StepBudgetError", "check_budget",
           "steps_of", "resolution", "refined_dt", "flag_unresolved", "UnresolvedStepWarning",
           "EARLY_DIVERGENCE_STEPS", "early_divergence_dt"]

#: Steps one run may take without ``force`` (about half a minute).
MAX_STEPS = 300_000_000
#: Steps of one kernel call (Python, and Ctrl-C, get control back after each).
MAX_STEPS_PER_CALL = 20_000_000
#: A measurement window shorter than this many steps measures nothing.
MIN_STEPS_PER_WINDOW = 64
#: Floor of the a-posteriori check: steps per measured chattering period.
MIN_STEPS_PER_PERIOD = 32
#: Floor of the a-posteriori check: steps per fastest time scale of the loop.
MIN_STEPS_PER_TIME_SCALE = 1.0
#: Automatic refinements of the step after a run below a floor.
MAX_REFINEMENTS = 2
#: A divergence within this many steps of the start is the step's where the step does not resolve
#: the controller's time scale (:func:`early_divergence_dt`).
EARLY_DIVERGENCE_STEPS = 16
#: Runs estimated above this many steps show a progress bar in the CLI (a few seconds).
PROGRESS_MIN_STEPS = 20_000_000


#: The advice of the too-long-window error (dropped where the step cannot be raised).
WINDOW_HINT = "(raise dt, or give a faster disturbance / shorter t_final)"


class StepBudgetError(ValueError):
    """A run that would exceed the step budget (the message says what would bring it in; ``reason``
    is the message without that advice, for a caller whose own advice replaces it)."""

    def __init__(self, message: str, reason: str | None = None):
        super().__init__(message)
        self.reason = message if reason is None else reason


def steps_of(duration: float, dt: float) -> float:
    """Steps of ``duration`` at ``dt`` as a float (no int64 overflow for absurd ratios)."""
    return duration / dt


def check_budget(*, window: float, dt: float, total: float, force: bool, what: str) -> None:
    """Refuse a window that one kernel call cannot hold, a window with too few steps, and, unless
    ``force``, a run of more than :data:`MAX_STEPS` steps.

    Raises
    ------
    StepBudgetError
        Naming ``dt``, ``t_final`` or the loop and disturbance scales that set the window.
    """
    per_window = steps_of(window, dt)
    if not math.isfinite(per_window) or per_window > MAX_STEPS_PER_CALL:
        reason = (f"{what}: the measurement window of {window:.3g} s at dt = {dt:.3g} s needs {per_window:.3g} "
                  f"steps; one window may take at most {MAX_STEPS_PER_CALL:.0e}")
        raise StepBudgetError(f"{reason} {WINDOW_HINT}", reason=reason)
    if per_window < MIN_STEPS_PER_WINDOW:
        raise StepBudgetError(f"{what}: the measurement window of {window:.3g} s holds only {per_window:.3g} steps "
                              f"of dt = {dt:.3g} s; at least {MIN_STEPS_PER_WINDOW} are needed: use dt <= "
                              f"{window / MIN_STEPS_PER_WINDOW:.3g} s or a longer t_final")
    if not force and steps_of(total, dt) > MAX_STEPS:
        raise StepBudgetError(f"{what}: the run needs about {steps_of(total, dt):.3g} steps (dt = {dt:.3g} s over "
                              f"{total:.3g} s), more than the budget of {MAX_STEPS:.0e}; pass force=True "
                              "(--force) to run it anyway (it can be stopped with Ctrl-C)")


def resolution(r, loop) -> tuple[float | None, float]:
    """(steps per measured period or None, steps per fastest time scale) of a ``SimulationResult``.

    A window with Zeno steps has no period to resolve (None): its switching piles up inside grid
    steps, a sliding mode whose switching frequency the step itself sets (it rises as dt falls:
    002's relay on a relative-degree-2 loop, "converging to infinity"; the STA on 1000/s, where the
    step sets a "period" below one step and no refinement can resolve it)."""
    osc = r.oscillating and r.frequency > 0 and r.zeno_steps == 0
    per_period = (2 * math.pi / r.frequency / r.dt) if osc else None
    return per_period, fastest_time_scale(loop) / r.dt


def refined_dt(r, loop) -> float | None:
    """The step that would resolve ``r``, or None if ``r`` is resolved (module ``budget``)."""
    per_period, per_tau = resolution(r, loop)
    h = r.dt
    if per_period is not None and per_period < MIN_STEPS_PER_PERIOD:
        h = min(h, 2 * math.pi / r.frequency / STEPS_PER_PERIOD)
    if per_tau < MIN_STEPS_PER_TIME_SCALE:
        h = min(h, fastest_time_scale(loop) / STEPS_PER_TIME_CONSTANT)
    return h if h < r.dt else None


def early_divergence_dt(r, loop, controller, disturbance=None, sigma0: float = 1.0) -> float | None:
    """The step that resolves the controller's time scale from ``sigma0``
    (:func:`~chatter_gym.sim.stepsize.controller_time_scale` over
    :data:`~chatter_gym.sim.stepsize.STEPS_PER_TIME_CONSTANT`) if ``r`` diverged within its first
    :data:`EARLY_DIVERGENCE_STEPS` steps at a step longer than that, else None (module ``budget``)."""
    if not r.diverged or not r.t_final <= EARLY_DIVERGENCE_STEPS * r.dt:
        return None
    h = controller_time_scale(loop, controller, sigma0 or 1.0, disturbance) / STEPS_PER_TIME_CONSTANT
    return h if h < r.dt else None


def flag_unresolved(r, loop, warn: bool = True):
    per_period, _ = resolution(r, loop)
    better = refined_dt(r, loop)
    if better is not None and warn:
        shown = f"{per_period:.3g}" if per_period else "no"
        warnings.warn(f"dt = {r.dt:.3g} s does not resolve this run ({shown} "
                      f"steps per measured chattering period, {fastest_time_scale(loop) / r.dt:.3g} per fastest "
                      f"time scale; floors {MIN_STEPS_PER_PERIOD} and {MIN_STEPS_PER_TIME_SCALE:g}): its result is "
                      f"flagged resolved=False; dt = {better:.3g} s would resolve it (or leave dt automatic)",
                      UnresolvedStepWarning, stacklevel=3)
    return replace(r, resolved=better is None, steps_per_period=per_period)  # a SimulationResult


class UnresolvedStepWarning(UserWarning):
    """A fixed ``dt`` that does not resolve the run (see :mod:`chatter_gym.sim.budget`)."""

r"""The simulator: steady-state chattering by accurate simulation of a batch of loops.

From the model to the numbers: :mod:`~chatter_gym.sim.realization` (state space of a
:class:`~chatter_gym.params.Loop`), :mod:`~chatter_gym.sim.stepsize` (automatic step),
:mod:`~chatter_gym.sim.controllers` (a controller as a kernel row), :mod:`~chatter_gym.sim.batch`
(:class:`LoopBatch`, the only writer of the private numba kernel's arrays),
:mod:`~chatter_gym.sim.metrics` (named chattering metrics) and :mod:`~chatter_gym.sim.steady`
(:func:`simulate`: run until the chattering is steady). ``chatter-gym simulate`` is
:mod:`chatter_gym.cli.simulate`.
"""

from .batch import DEFAULT_STATE_BOUND, LoopBatch
from .controllers import controller_row, initial_mode, stretch_order
from .metrics import METRIC_KEYS, chattering_metrics
from .realization import Realization, realize
from .steady import DEFAULT_X0, SimulationResult, UnsteadyWarning, simulate, simulate_batch, window_length
from .stepsize import chattering_period_estimate, fastest_time_constant, phase_crossover, step_size

__all__ = ["LoopBatch", "DEFAULT_STATE_BOUND", "controller_row", "initial_mode", "stretch_order", "METRIC_KEYS",
           "chattering_metrics", "Realization", "realize", "DEFAULT_X0", "SimulationResult", "UnsteadyWarning", "simulate",
           "simulate_batch", "window_length", "chattering_period_estimate", "fastest_time_constant",
           "phase_crossover", "step_size"]

"""chatter-gym: chattering in sliding-mode control.

Predict it with harmonic balance (:mod:`chatter_gym.hb`), measure it in accurate simulation
(:func:`simulate`, one batched numba kernel), and learn gain schedules against it
(``gymnasium.make("Chattering-v0")``).
"""

import os as _os

from .numba_cache import clear_stale as _clear_stale

if _os.environ.get("CHATTER_GYM_NUMBA_CHECK", "1") != "0":  # before any numba function loads its cache
    _clear_stale()

from .params import Disturbance, FirstOrderSMC, Loop, PowerFractional, SuperTwisting, TransferFunction
from .sim import LoopBatch, SimulationResult, simulate, simulate_batch

__all__ = ["Disturbance", "FirstOrderSMC", "Loop", "PowerFractional", "SuperTwisting", "TransferFunction", "LoopBatch",
           "SimulationResult", "simulate", "simulate_batch"]
__version__ = "0.1.0"

# --- environment registration (chatter_gym.envs.registration: the ids and their built-in arguments);
# the env modules import neither SB3 nor matplotlib
from .envs.registration import register as _register  # noqa: E402

_register()

"""chatter-gym: chattering in sliding-mode control.

Predict it with harmonic balance (:func:`harmonic_balance`, :func:`design_sta`), measure it in
accurate simulation (:func:`simulate`, :func:`simulate_batch`, :class:`LoopBatch`: one batched numba
kernel), and learn gain schedules against it (``gymnasium.make("Chattering-v0")``).

Importing the package is cheap: it registers the env ids (their entry points are strings) and
imports the names below on first use.

>>> import chatter_gym as cg
>>> res = cg.harmonic_balance(cg.Loop.second_order_actuator(0.2), cg.FirstOrderSMC(66.0))
>>> s = res.solutions[0]
>>> print(f"A = {s.amplitude:.4f}, w = {s.frequency:.4f} rad/s, stable: {s.stable}")
A = 8.4034, w = 5.0000 rad/s, stable: True
"""

import importlib as _importlib
import os as _os

from .numba_cache import clear_stale as _clear_stale

if _os.environ.get("CHATTER_GYM_NUMBA_CHECK", "1") != "0":  # before any numba function loads its cache
    _clear_stale()

__all__ = ["Loop", "TransferFunction", "FirstOrderSMC", "SuperTwisting", "PowerFractional", "Disturbance",
           "simulate", "simulate_batch", "LoopBatch", "SimulationResult", "harmonic_balance", "design_sta"]
__version__ = "0.1.0"

#: Exported name -> the module that defines it (imported on first use, by :func:`__getattr__`).
_HOME = {**dict.fromkeys(("Loop", "TransferFunction", "FirstOrderSMC", "SuperTwisting", "PowerFractional",
                          "Disturbance"), "chatter_gym.params"),
         **dict.fromkeys(("simulate", "simulate_batch", "SimulationResult"), "chatter_gym.sim.steady"),
         "LoopBatch": "chatter_gym.sim.batch", "harmonic_balance": "chatter_gym.hb.solver",
         "design_sta": "chatter_gym.hb.design"}
#: Subpackages reachable as attributes (``chatter_gym.sim``) without their own import statement.
_SUBPACKAGES = ("hb", "sim", "envs", "orbits", "reproduce", "sweep", "cli", "params", "designs", "validation",
                "execution", "numba_cache")


def __getattr__(name: str):
    if name in _HOME:
        value = getattr(_importlib.import_module(_HOME[name]), name)
        globals()[name] = value  # later lookups skip this function
        return value
    if name in _SUBPACKAGES:
        return _importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__, *_SUBPACKAGES})


# --- environment registration: the ids and their built-in arguments (chatter_gym.envs.registration)
from .envs.registration import register as _register  # noqa: E402

_register()

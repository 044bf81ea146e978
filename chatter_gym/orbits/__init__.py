r"""Exact periodic chattering orbits of the nominal loop, their stability and continuation, and the
forced loop's dynamics (docs/orbits.md).

* :func:`orbit`: one periodic orbit, converged in the step size, with its Floquet multipliers
  (``method="shooting"`` on the simulator's flow map for any controller; ``"exact"``, the relay's
  closed form; ``"compiled"``, shooting in one numba call for symmetric orbits);
* :func:`continuation` of an orbit in one parameter (:func:`parameter_family`), with its folds,
  period doublings, pitchforks and Neimark-Sacker points (:class:`Branch`, :class:`Bifurcation`);
* :func:`harmonic_balance_floquet` and :func:`floquet_check`: harmonic balance's solutions with
  ``stable`` from the exact orbit's multipliers;
* :func:`forced_dynamics`: the disturbed loop's verdict (periodic, quasi-periodic or chaotic) from
  :func:`largest_lyapunov` of its stroboscopic map and the 0-1 test; :func:`lorenz_map` is the
  reference chaotic system the exponent is checked on.

The loop is seen only through :class:`LoopFlow`, the simulation kernel's flow map: the physics stays
written once, in the kernel.

>>> from chatter_gym.params import FirstOrderSMC, Loop
>>> o = orbit(Loop.second_order_actuator(0.1), FirstOrderSMC(1.0, hysteresis=0.01), method="exact")
>>> print(f"T = {o.period:.6f} s, sup|sigma| = {o.amplitude:.6f}, stable: {o.stable}")
T = 0.725264 s, sup|sigma| = 0.083434, stable: True
"""

from ._continuation import continuation, parameter_family
from ._forced import ForcedDynamics, LyapunovEstimate, forced_dynamics, largest_lyapunov, lorenz_map
from ._hb_check import floquet_check, harmonic_balance_floquet
from ._orbit import orbit
from ._results import Bifurcation, Branch, OrbitResult
from ._shooting import LoopFlow, NewtonFailed

__all__ = ["orbit", "continuation", "parameter_family", "harmonic_balance_floquet", "floquet_check",
           "forced_dynamics", "largest_lyapunov", "lorenz_map", "LoopFlow", "OrbitResult", "Branch",
           "Bifurcation", "ForcedDynamics", "LyapunovEstimate", "NewtonFailed"]

"""Exact periodic chattering orbits: shooting on the simulation kernel, Floquet multipliers,
pseudo-arclength continuation, and Lyapunov exponents of the forced loop (docs/orbits.md)."""

from .continuation import continuation
from .family import parameter_family
from .flow import LoopFlow
from .forced import ForcedDynamics, forced_dynamics
from .hb_check import floquet_check, harmonic_balance_floquet
from .lyapunov import LyapunovEstimate, largest_lyapunov, lorenz_map
from .orbit import orbit
from .results import Bifurcation, Branch, OrbitResult
from .shooting import NewtonFailed

__all__ = ["orbit", "continuation", "parameter_family", "harmonic_balance_floquet", "floquet_check",
           "forced_dynamics", "largest_lyapunov", "lorenz_map", "LoopFlow", "OrbitResult", "Branch",
           "Bifurcation", "ForcedDynamics", "LyapunovEstimate", "NewtonFailed"]

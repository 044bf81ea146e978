"""Exact periodic chattering orbits: shooting on the simulation kernel, Floquet multipliers,
pseudo-arclength continuation, and Lyapunov exponents of the forced loop."""

from .flow import LoopFlow
from .orbit import orbit
from .results import Bifurcation, Branch, OrbitResult
from .shooting import NewtonFailed

__all__ = ["LoopFlow", "orbit", "OrbitResult", "Branch", "Bifurcation", "NewtonFailed"]

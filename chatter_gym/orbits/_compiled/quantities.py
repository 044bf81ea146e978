"""The quantities an orbit's levels converge (:data:`QUANTITIES`) and their values from the kernel's raw
metrics row, in a module of their own: :mod:`.phase_lock`'s numba call uses them, and importing them
from :mod:`chatter_gym.orbits._levels` put the Python shooting, the simulator and HB into its import closure (so the
numba-cache guard, :mod:`chatter_gym.numba_cache`, recompiled it whenever any of them changed)."""

from __future__ import annotations

import numpy as np
from numba import njit

QUANTITIES = ("period", "amplitude", "power", "first_harmonic")


@njit(cache=True, error_model="numpy")
def quantity_values(met):
    """The level's :data:`QUANTITIES` (in that order) from the kernel's raw metrics row:
    :func:`chatter_gym.sim.metrics.chattering_metrics`'s definitions for an oscillating run (>= 2 up
    markers; tested equal to it), without its small-array calls; in numba, for the locked
    levels' own call (:mod:`.phase_lock`)."""
    span = met[2] - met[1]  # t_last - t_first
    return np.array([span / (met[0] - 1), met[4], met[3] / span, met[7] / met[8]])


def level_quantities(met: np.ndarray) -> dict:
    """:func:`quantity_values` by name."""
    return dict(zip(QUANTITIES, quantity_values(met).tolist()))

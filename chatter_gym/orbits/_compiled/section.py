"""Where an orbit crosses its section: the marker level (the switch into mode +1) and the crossing
from three runs that end just before it (shared by the Python shooting, :mod:`chatter_gym.orbits._orbit`, and
the compiled one, :mod:`.orbit`)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ...params import FirstOrderSMC


def marker_level(controller) -> float:
    """Value of sigma at the up marker (the switch into mode +1): +b for a relay with hysteresis, +eps
    at the edge of a boundary layer, 0 for the ideal switches of the relay, STA and PFSM."""
    if isinstance(controller, FirstOrderSMC):
        return controller.hysteresis + controller.boundary_layer
    return 0.0


def time_from_base(tau: float, T: float) -> float:
    """The crossing's time after the base point z of a symmetric orbit, from its time ``tau`` after the
    mirror point -z (which the orbit reaches T/2 after z), within one period."""
    return tau + 0.5 * T if tau < 0.5 * T else tau - 0.5 * T


def section_crossing(g, times: np.ndarray, states: np.ndarray):
    """The crossing from three runs ending at ``times`` (equally spaced, latest first) in ``states``,
    where sigma - level is ``g``: the root of the quadratic through g, and the state interpolated
    there (Lagrange). Returns (state, time)."""
    state, t = crossing(float(g[0]), float(g[1]), float(g[2]), np.asarray(times, dtype=float),
                        np.ascontiguousarray(states, dtype=float))
    return state, float(t)


@njit(cache=True, error_model="numpy")
def crossing(g0, g1, g2, times, states):
    """:func:`section_crossing` in numba (its one implementation; the compiled shooting calls it there)."""
    # g at x = 0, -1, -2 (x: time in units of the runs' spacing); g(x) = c x^2 + b x + g0 through them
    c = 0.5 * (g0 - 2 * g1 + g2)
    b = g0 - g1 + c
    lin = -g0 / (g0 - g1)
    disc = b * b - 4 * c * g0
    r = lin
    if c != 0 and disc >= 0:
        q = -0.5 * (b + math.copysign(math.sqrt(disc), b))
        best = math.inf
        for x in (q / c, g0 / q if q != 0 else math.nan):  # the root closest to the secant's
            if math.isfinite(x) and abs(x - lin) < best:
                r, best = x, abs(x - lin)
    w0, w1, w2 = 0.5 * (r + 1) * (r + 2), -r * (r + 2), 0.5 * r * (r + 1)
    state = np.empty(states.shape[1])
    for q in range(states.shape[1]):
        state[q] = w0 * states[0, q] + w1 * states[1, q] + w2 * states[2, q]
    return state, times[0] + r * (times[0] - times[1])

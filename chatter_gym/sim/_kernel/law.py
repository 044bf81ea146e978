r"""The control law: the one place in the kernel where a controller family is written.

Every path of the kernel calls these scalar functions: the generic right-hand side
(:func:`~chatter_gym.sim._kernel.field._rhs`), the recorded output
(:func:`~chatter_gym.sim._kernel.field._control`), the 3-state scalar field
(:func:`~chatter_gym.sim._kernel.field._field3`, under the 3-state fast path, careful step and stretched
sub-steps), the event location (:mod:`~chatter_gym.sim._kernel.events`) and through
``_run_one`` the orbits' compiled shooting. The unified controller (see
:mod:`~chatter_gym.sim._kernel.driver`) is

.. math::

    u = -M\,r(\sigma) - k_1 s\,|\sigma|^{\rho} + v, \qquad \dot v = -k_2 s,

with the discrete mode :math:`s \in \{-1, 0, +1\}`; the mode holds while the event function
:math:`g = c_g \sigma + d_g` of the mode is positive and changes to :func:`next_mode` at its zero.
A new controller family is a new column of the controller row (``sim/controllers.py``) read here.
"""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True, error_model="numpy", inline="always")
def rpow(x, rho):
    """|sigma|^rho: sqrt for the super-twisting exponent, pow otherwise."""
    return math.sqrt(x) if rho == 0.5 else x ** rho


@njit(cache=True, error_model="numpy", inline="always")
def control(sig, v, mode, qv, M, eps, k1, rho):
    """The control u in mode ``mode`` at sigma with integrator state v (``M, eps, k1, rho``: the
    controller row's columns). ``qv >= 0`` is the value of :math:`|\\sigma|^\\rho` to use (carried as
    its own variable in stretched sub-steps); ``qv < 0``: from sigma, continued by 0 beyond the
    switching point of the frozen mode."""
    u = v
    if M > 0.0:
        if mode == 0:
            u -= M * sig / eps
        else:
            u -= M * mode
    if k1 > 0.0 and mode != 0:
        if qv >= 0.0:
            u -= k1 * mode * qv
        else:
            a = mode * sig
            if a > 0.0:
                u -= k1 * mode * rpow(a, rho)
    return u


@njit(cache=True, error_model="numpy", inline="always")
def integrator_rate(mode, k2):
    """dv/dt of the integral term in mode ``mode``."""
    return -k2 * mode


@njit(cache=True, error_model="numpy")
def event_fn(mode, sig, eps, b):
    """Event function g = cg*sigma + dg of the mode (the mode holds while g > 0): (cg, dg); eps the
    boundary layer, b the hysteresis."""
    if eps > 0.0:
        if mode == 0:
            return (-1.0 if sig >= 0.0 else 1.0), eps
        return float(mode), -eps
    return float(mode), b


@njit(cache=True, error_model="numpy")
def next_mode(mode, sig, eps):
    """The mode entered at the zero of the event function of ``mode`` (sigma there: ``sig``)."""
    if eps > 0.0:
        if mode != 0:
            return 0
        return 1 if sig >= 0.0 else -1
    return -mode

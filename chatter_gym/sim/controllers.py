"""The controller encoding: a controller dataclass as one kernel parameter row, and its initial mode.

Row columns: :data:`CONTROLLER_COLUMNS` = [M, k1, k2, rho, b, eps, m_stretch]."""

from __future__ import annotations

import math

import numpy as np

from ..params import FirstOrderSMC, PowerFractional, SuperTwisting

__all__ = ["controller_row", "stretch_order", "initial_mode", "CONTROLLER_COLUMNS", "N_CTRL", "C_M", "C_K1", "C_K2",
           "C_RHO", "C_B", "C_EPS", "C_MSUB", "INTEGRAL_TOL"]

#: Columns of a kernel controller row (the kernel's layout, ``sim/_kernel/layout.py``, imports them).
CONTROLLER_COLUMNS = ("M", "k1", "k2", "rho", "b", "eps", "m_stretch")
C_M, C_K1, C_K2, C_RHO, C_B, C_EPS, C_MSUB = range(len(CONTROLLER_COLUMNS))
N_CTRL = len(CONTROLLER_COLUMNS)
#: m rho counts as an integer within this (the stretch is then exact: smooth integrand)
INTEGRAL_TOL = 1e-9


def controller_row(controller) -> np.ndarray:
    """Kernel parameter row [M, k1, k2, rho, b, eps, m_stretch] of a controller dataclass."""
    if isinstance(controller, FirstOrderSMC):
        return np.array([controller.M, 0.0, 0.0, 0.5, controller.hysteresis, controller.boundary_layer, 0.0])
    if isinstance(controller, SuperTwisting):
        return np.array([0.0, controller.k1, controller.k2, controller.rho, 0.0, 0.0, stretch_order(controller.rho)])
    if isinstance(controller, PowerFractional):
        return np.array([0.0, controller.beta, 0.0, controller.rho, 0.0, 0.0, stretch_order(controller.rho)])
    raise ValueError(f"controller must be FirstOrderSMC, SuperTwisting or PowerFractional, got {controller!r}")


def stretch_order(rho: float) -> int:
    r"""Order m of the stretch at events: with :math:`t - t_e \sim \theta^m`,
    :math:`|\sigma|^\rho \sim \theta^{m\rho}` is smooth when :math:`m\rho` is an integer."""
    for m in range(2, 13):
        if abs(m * rho - round(m * rho)) < INTEGRAL_TOL:
            return m
    return min(16, math.ceil(4.0 / rho))


def initial_mode(controller, sigma0: float) -> int:
    if isinstance(controller, FirstOrderSMC) and controller.boundary_layer > 0 and abs(sigma0) < controller.boundary_layer:
        return 0
    return 1 if sigma0 >= 0 else -1

"""One-parameter families of loops and controllers, for continuation."""

from __future__ import annotations

import dataclasses
import re

from ..params import Loop, TransferFunction

__all__ = ["parameter_family", "PARAMETER_HELP"]

PARAMETER_HELP = ("mu (paper-000 loop), a controller field (M, hysteresis, boundary_layer, k1, k2, rho, beta), "
                  "or a coefficient plant_num[i], plant_den[i], actuator_num[i], actuator_den[i] "
                  "(index i from the highest power)")
_COEF = re.compile(r"^(plant|actuator)_(num|den)\[(\d+)\]$")


def parameter_family(loop: Loop, controller, name: str):
    """``(family, value)``: ``family(p)`` is ``(loop, controller)`` with parameter ``name`` set to ``p``,
    ``value`` its value in the given loop and controller."""
    if name == "mu":
        if loop.mu is None:
            raise ValueError("parameter 'mu' needs the paper-000 loop (Loop.second_order_actuator)")
        return (lambda p: (Loop.second_order_actuator(p), controller)), loop.mu
    fields = {f.name for f in dataclasses.fields(controller)}
    if name in fields:
        return (lambda p: (loop, dataclasses.replace(controller, **{name: p}))), float(getattr(controller, name))
    m = _COEF.match(name)
    if m:
        part, which, i = m.group(1), m.group(2), int(m.group(3))
        tf = getattr(loop, part)
        coeffs = list(getattr(tf, which))
        if i >= len(coeffs):
            raise ValueError(f"{name}: the {part} {which} has {len(coeffs)} coefficients")

        def fam(p, part=part, which=which, i=i, tf=tf):
            c = list(getattr(tf, which))
            c[i] = p
            new = TransferFunction(tuple(c), tf.den) if which == "num" else TransferFunction(tf.num, tuple(c))
            return (Loop(new, loop.actuator) if part == "plant" else Loop(loop.plant, new)), controller
        return fam, float(coeffs[i])
    raise ValueError(f"unknown continuation parameter {name!r}: use {PARAMETER_HELP}; the controller has {sorted(fields)}")

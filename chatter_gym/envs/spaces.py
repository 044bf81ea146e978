r"""Action <-> gains maps and the observation squashing of ``Chattering-v0``.

Gains are set relative to the designer's bounds :math:`\delta = \alpha`, :math:`\Delta = \alpha\Omega`
(000 eq. 2), so that one action means the same design at every operating condition:

.. math:: k_1 = c_1\sqrt\Delta,\qquad k_2 = c_2\Delta,\qquad M = m\,\delta,

and each coefficient is mapped on a log scale from an action component :math:`a \in [-1, 1]`:
:math:`c = \exp\big(\ln c_{lo} + \tfrac{a+1}{2}(\ln c_{hi} - \ln c_{lo})\big)`.

Every observation component is the bounded, strictly monotone squash
:math:`o = \tanh\big((\log_{10}x - c)/s\big) \in [-1, 1]` of a positive quantity :math:`x`
(``0`` maps to ``-1``), with fixed centres and scales (:data:`OBS_SCALES`) that do not depend on the
sampling ranges: a policy trained on one range sees the same observation for the same condition in
an env with wider ranges.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from gymnasium import spaces

from ..params import SCALE_RANGE, FirstOrderSMC, SuperTwisting, check_positive

__all__ = ["CONTROLLERS", "DEFAULT_C1_RANGE", "DEFAULT_C2_RANGE", "DEFAULT_M_RANGE", "OBS_SCALES",
           "ActionMap", "action_to_gains", "gains_to_action", "squash_log", "unsquash_log", "check_range"]

CONTROLLERS = ("sta", "fosmc", "hybrid")
#: k1 / sqrt(Delta): contains Levant's 1.5, the HB-optimal 2.127 (amplitude) and 1.504 (power).
DEFAULT_C1_RANGE = (0.5, 8.0)
#: k2 / Delta: contains 1.1 and the non-robust k2 < Delta, and large k2 that reject a fast F.
DEFAULT_C2_RANGE = (0.25, 8.0)
#: M / delta: contains the classical 1.1 and the non-robust M < delta.
DEFAULT_M_RANGE = (0.25, 8.0)
#: (centre, scale) of log10 for each observed quantity.
OBS_SCALES = {"mu": (-2.0, 1.0), "delta": (0.0, 0.5), "Delta": (1.0, 1.5),
              "amplitude": (-3.0, 2.0), "frequency": (1.5, 1.5), "power": (-2.0, 3.0)}


def check_range(name: str, value, lo_limit: float = 0.0) -> tuple[float, float]:
    """Validate a ``(lo, hi)`` pair with ``lo_limit < lo <= hi < inf``; ValueError names ``name``."""
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a pair (lo, hi) of finite numbers > {lo_limit}, got {value!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo_limit < lo <= hi):
        raise ValueError(f"{name} must be a pair (lo, hi) with {lo_limit} < lo <= hi < inf, got {value!r}")
    if lo_limit == 0.0 and not (SCALE_RANGE[0] <= lo and hi <= SCALE_RANGE[1]):
        raise ValueError(f"{name} must lie in [{SCALE_RANGE[0]:g}, {SCALE_RANGE[1]:g}] (out-of-scale values are "
                         f"not modelled), got {value!r}")
    return lo, hi


def squash_log(x, name: str) -> np.ndarray:
    """Observation of the positive quantity ``x``: ``tanh((log10 x - c) / s)``, in [-1, 1]."""
    c, s = OBS_SCALES[name]
    with np.errstate(divide="ignore"):
        lx = np.log10(np.maximum(np.asarray(x, dtype=float), 0.0))
    # log10(0) = -inf squashes to exactly -1; +inf to +1: the map is total, never NaN
    return np.tanh((lx - c) / s)


def unsquash_log(o, name: str) -> np.ndarray:
    """Inverse of :func:`squash_log` (for reading conditions back out of a ``"full"`` observation)."""
    c, s = OBS_SCALES[name]
    o = np.clip(np.asarray(o, dtype=float), -1 + 1e-15, 1 - 1e-15)
    return 10.0 ** (c + s * np.arctanh(o))


def clipped_action(action, dim: int) -> np.ndarray:
    """``action`` as floats of last dimension ``dim``, checked finite, clipped into [-1, 1] (the
    Gymnasium convention for a Box action: the one silent clip)."""
    a = np.asarray(action, dtype=float)
    if a.shape[-1:] != (dim,):
        raise ValueError(f"action must have last dimension {dim}, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"action must be finite, got {action!r}")
    return np.clip(a, -1.0, 1.0)


def _to_coef(a, rng):
    lo, hi = math.log(rng[0]), math.log(rng[1])
    return np.exp(lo + 0.5 * (np.asarray(a, dtype=float) + 1.0) * (hi - lo))


def _bounds(name: str, x: np.ndarray) -> np.ndarray:
    """``x`` if every entry is finite and > 0, else a ValueError naming ``name``."""
    if not (np.isfinite(x) & (x > 0)).all():
        raise ValueError(f"{name} must be finite and > 0, got {x!r}")
    return x


def _to_action(c, rng, name):
    lo, hi = math.log(rng[0]), math.log(rng[1])
    c = np.asarray(c, dtype=float)
    if not (np.isfinite(c) & (c > 0)).all():
        raise ValueError(f"{name} must be finite and > 0, got {c!r}")
    # np.clip's result, without its wrapper's cost (finite values: the same bits)
    return np.minimum(np.maximum(2.0 * (np.log(c) - lo) / (hi - lo) - 1.0, -1.0), 1.0) if hi > lo else np.zeros_like(c)


@dataclass(frozen=True)
class ActionMap:
    """The action space of one controller family and its maps to and from gains.

    Parameters
    ----------
    controller : {"sta", "fosmc", "hybrid"}
        ``"sta"``: action ``[a_c1, a_c2]``; ``"fosmc"``: ``[a_m]``; ``"hybrid"``:
        ``[a_select, a_c1, a_c2, a_m]`` with STA when ``a_select >= 0``, else FOSMC.
    c1_range, c2_range, m_range : (lo, hi)
        Ranges of :math:`k_1/\\sqrt\\Delta`, :math:`k_2/\\Delta`, :math:`M/\\delta` (action -1 to +1).
    """

    controller: str = "sta"
    c1_range: tuple[float, float] = DEFAULT_C1_RANGE
    c2_range: tuple[float, float] = DEFAULT_C2_RANGE
    m_range: tuple[float, float] = DEFAULT_M_RANGE

    def __post_init__(self) -> None:
        if self.controller not in CONTROLLERS:
            raise ValueError(f"controller must be one of {CONTROLLERS}, got {self.controller!r}")
        for name in ("c1_range", "c2_range", "m_range"):
            object.__setattr__(self, name, check_range(name, getattr(self, name)))

    @property
    def dim(self) -> int:
        return {"sta": 2, "fosmc": 1, "hybrid": 4}[self.controller]

    @property
    def space(self) -> spaces.Box:
        return spaces.Box(-1.0, 1.0, shape=(self.dim,), dtype=np.float32)

    def coefficients(self, action) -> dict[str, np.ndarray]:
        """Map actions ``(..., dim)`` (clipped into [-1, 1]) to ``sta`` (bool), ``c1``, ``c2``, ``m``."""
        a = clipped_action(action, self.dim)
        shape = a.shape[:-1]
        if self.controller == "sta":
            sta, a1, a2, am = np.ones(shape, bool), a[..., 0], a[..., 1], np.zeros(shape)
        elif self.controller == "fosmc":
            sta, a1, a2, am = np.zeros(shape, bool), np.zeros(shape), np.zeros(shape), a[..., 0]
        else:
            sta, a1, a2, am = a[..., 0] >= 0, a[..., 1], a[..., 2], a[..., 3]
        return {"sta": sta, "c1": _to_coef(a1, self.c1_range), "c2": _to_coef(a2, self.c2_range),
                "m": _to_coef(am, self.m_range)}

    def action_to_gains(self, action, delta: float, Delta: float) -> FirstOrderSMC | SuperTwisting:
        """The controller that ``action`` applies at bounds ``delta``, ``Delta``."""
        delta, Delta = check_positive("delta", delta), check_positive("Delta", Delta)
        c = self.coefficients(np.asarray(action, dtype=float).reshape(self.dim))
        if bool(c["sta"]):
            return SuperTwisting(float(c["c1"]) * math.sqrt(Delta), float(c["c2"]) * Delta)
        return FirstOrderSMC(float(c["m"]) * delta)

    def gains_to_action(self, controller, delta: float, Delta: float) -> np.ndarray:
        """Inverse of :meth:`action_to_gains` (gains outside the ranges map to the box edge)."""
        delta, Delta = check_positive("delta", delta), check_positive("Delta", Delta)
        a = np.zeros(self.dim)
        if isinstance(controller, SuperTwisting):
            if self.controller == "fosmc":
                raise ValueError("controller: an STA cannot be applied by the 'fosmc' family")
            a1 = _to_action(controller.k1 / math.sqrt(Delta), self.c1_range, "k1")
            a2 = _to_action(max(controller.k2, 1e-300) / Delta, self.c2_range, "k2")
            a[:] = [a1, a2] if self.controller == "sta" else [1.0, a1, a2, 0.0]
        elif isinstance(controller, FirstOrderSMC):
            if self.controller == "sta":
                raise ValueError("controller: a FOSMC cannot be applied by the 'sta' family")
            am = _to_action(controller.M / delta, self.m_range, "M")
            a[:] = [am] if self.controller == "fosmc" else [-1.0, 0.0, 0.0, am]
        else:
            raise ValueError(f"controller must be SuperTwisting or FirstOrderSMC, got {controller!r}")
        return a.astype(np.float32)

    def gains_to_actions(self, sta, k1, k2, M, delta, Delta) -> np.ndarray:
        """:meth:`gains_to_action` for N controllers at once: the STA ``(k1, k2)`` where ``sta``, the
        relay ``M`` elsewhere (the other family's gains are ignored), at bounds ``delta``, ``Delta``
        (arrays broadcast to N); ``(N, dim)`` float32 actions, each bit for bit the scalar one's (the
        same :func:`_to_action`; tests/envs/test_env_vector_reset.py checks the rows against it).

        >>> amap = ActionMap("hybrid")
        >>> amap.gains_to_actions([True, False], [2.0, 0.0], [1.1, 0.0], [0.0, 1.1], 1.0, 1.0).round(3)
        array([[ 1.   ,  0.   , -0.145,  0.   ],
               [-1.   ,  0.   ,  0.   , -0.145]], dtype=float32)
        """
        cols = [np.asarray(sta, bool), *(np.asarray(x, dtype=float) for x in (k1, k2, M, delta, Delta))]
        if len({c.shape for c in cols}) > 1:
            cols = np.broadcast_arrays(*cols)
        if cols[0].ndim != 1:
            cols = [np.atleast_1d(c).ravel() for c in cols]
        sta, k1, k2, M, delta, Delta = cols
        if self.controller == "fosmc" and sta.any():
            raise ValueError("controller: an STA cannot be applied by the 'fosmc' family")
        if self.controller == "sta" and not sta.all():
            raise ValueError("controller: a FOSMC cannot be applied by the 'sta' family")
        a = np.zeros((len(sta), self.dim))
        # (rows, columns) of the STA's (a_c1, a_c2) and of the relay's a_m, or None where no row has them
        if self.controller == "hybrid":
            on, off = np.flatnonzero(sta), np.flatnonzero(~sta)
            a[on, 0], a[off, 0] = 1.0, -1.0
            sta_at, relay_at = (on, (1, 2)) if len(on) else None, (off, 3) if len(off) else None
        else:
            every = slice(None)
            sta_at, relay_at = ((every, (0, 1)), None) if self.controller == "sta" else (None, (every, 0))
        if sta_at is not None:
            rows, (j1, j2) = sta_at
            D = _bounds("Delta", Delta[rows])
            a[rows, j1] = _to_action(k1[rows] / np.sqrt(D), self.c1_range, "k1")
            a[rows, j2] = _to_action(np.maximum(k2[rows], 1e-300) / D, self.c2_range, "k2")
        if relay_at is not None:
            rows, jm = relay_at
            a[rows, jm] = _to_action(M[rows] / _bounds("delta", delta[rows]), self.m_range, "M")
        return a.astype(np.float32)


def action_to_gains(action, delta: float, Delta: float, controller: str = "sta", **ranges):
    """Functional form of :meth:`ActionMap.action_to_gains` (``ranges``: ``c1_range`` etc.)."""
    return ActionMap(controller, **ranges).action_to_gains(action, delta, Delta)


def gains_to_action(gains, delta: float, Delta: float, controller: str = "sta", **ranges) -> np.ndarray:
    """Functional form of :meth:`ActionMap.gains_to_action`."""
    return ActionMap(controller, **ranges).gains_to_action(gains, delta, Delta)

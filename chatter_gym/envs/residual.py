r"""Residual actions: ``actions="residual"`` of ``Chattering-v0`` (``controller="hybrid"`` only).

Residual policy learning (Silver et al. 2018; Johannink et al. 2019): each action is a bounded
*correction* of a fixed controller, here ``hb_reward_rule``, the HB design for the env's own
reward (:mod:`chatter_gym.hb.reward`). The physics is the hybrid family's; only the map from
actions to gains differs. For the action ``[a_select, a_c1, a_c2, a_m]`` and the rule's choice at
the current condition (STA with :math:`c_1^\star` of :func:`~chatter_gym.hb.sta_hb_reward_c1` and
:math:`c_2 = 1.1`, or FOSMC with :math:`m = 1.1`):

* family: STA iff :math:`a_{select} + s \ge 0`, :math:`s = \pm` ``residual_select_offset`` (+ where
  the rule picks STA), so the zero action keeps the rule's family;
* coefficients: :math:`\ln c = \ln c_{rule} + \mathrm{sign}(a)\,\frac{(|a| - b)^+}{1 - b}\ln r`, with
  the dead band :math:`b` = :data:`RESIDUAL_DEADBAND`, :math:`r` = ``residual_scale``, reflected at
  (or, ``residual_edge="clip"``, clipped to) the edges of the action box.

The zero action applies the rule's gains bit for bit as the absolute map applies them. Under the
``"measured"`` observation the base is ``hb_identify``'s design (the rule at the :math:`\hat\mu`
identified from the last interval). ``c1_detent`` (env keyword ``residual_detent``) adds a second
exact band of :math:`a_{c1}` at the :math:`\mu^*` rule's :math:`c_1`. The dead band's reason, the
detent's piecewise map and the tests behind each claim: docs/env.md, "Residual actions".
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from gymnasium import spaces

from ..designs import K2_FACTOR, M_FACTOR
from ..params import FirstOrderSMC, SuperTwisting, check_positive
from .spaces import DEFAULT_C1_RANGE, DEFAULT_C2_RANGE, DEFAULT_M_RANGE, ActionMap, check_range, clipped_action

__all__ = ["ResidualActionMap", "DEFAULT_RESIDUAL_SCALE", "RESIDUAL_SCALE_RANGE", "RESIDUAL_DEADBAND", "DETENT_BAND",
           "DEFAULT_SELECT_OFFSET", "RESIDUAL_EDGES", "check_select_offset", "check_edge"]

#: Largest factor by which a residual action changes a coefficient of the rule.
DEFAULT_RESIDUAL_SCALE = 2.0
RESIDUAL_SCALE_RANGE = (1.01, 100.0)
#: Residual actions with abs(a) <= this apply the rule's coefficient exactly.
RESIDUAL_DEADBAND = 0.25
#: Positive a_c1 in this band applies the second detent's c1 exactly (``c1_detent``).
DETENT_BAND = (0.4, 0.65)
#: What a correction beyond an edge of the action box does: "reflect" back into the box (default),
#: or "clip" to the edge (where the rule sits on that edge: the rule's coefficient, exactly).
RESIDUAL_EDGES = ("reflect", "clip")
#: s of the family rule: STA iff a_select + s >= 0, s = +offset where the rule picks STA, -offset elsewhere.
DEFAULT_SELECT_OFFSET = 0.5


def check_select_offset(value) -> float:
    """``residual_select_offset`` as a float in (0, 1), or a ``ValueError`` naming it: a_select = +-1
    must override the rule's family either way."""
    s = check_positive("residual_select_offset", value)
    if not s < 1.0:
        raise ValueError(f"residual_select_offset must lie in (0, 1), got {value!r}")
    return s


#: A rule's coefficient this close (relative) to an edge sits on it (the float32 round trip of its action)
_ON_EDGE = 1e-6


def check_edge(value) -> str:
    """``residual_edge`` as one of :data:`RESIDUAL_EDGES`, or a ``ValueError`` naming it."""
    if not isinstance(value, str) or value not in RESIDUAL_EDGES:
        raise ValueError(f"residual_edge must be one of {RESIDUAL_EDGES}, got {value!r}")
    return value


def _reflect(u: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """``u`` reflected once at each edge of ``[lo, hi]``, then clipped (a range narrower than the
    residual's span cannot be reflected into further)."""
    u = np.where(u < lo, 2 * lo - u, u)
    u = np.where(u > hi, 2 * hi - u, u)
    return np.clip(u, lo, hi)


@dataclass(frozen=True)
class ResidualActionMap:
    """Residual actions of the hybrid family and their maps to and from gains (module docstring).

    Parameters
    ----------
    rule_c1 : float
        :math:`c_1` of the rule's STA (``sta_hb_reward``'s for the env's weights and box).
    residual_scale : float in [1.01, 100]
        :math:`r`, the largest factor of a correction.
    c1_range, c2_range, m_range : (lo, hi)
        The action box; each must contain the rule's coefficient.
    c1_detent : float or None
        :math:`c_1` of a second design applied exactly on :data:`DETENT_BAND` of :math:`a_{c1}`
        (module docstring); it must lie strictly between the rule's :math:`c_1` and
        ``residual_scale`` times it. None: no second detent (the registered ids).
    select_offset : float in (0, 1)
        :math:`|s|` of the family rule (module docstring; 1/2 by default): the zero action keeps the
        rule's family for any value, and an override needs :math:`|a_{select}| > |s|` the other way.
    edge : {"reflect", "clip"}
        A correction beyond an edge of the box: reflected back into it (default), or clipped to the
        edge, where a rule that sits on that edge keeps its coefficient exactly (:data:`RESIDUAL_EDGES`).
    """

    rule_c1: float
    residual_scale: float = DEFAULT_RESIDUAL_SCALE
    c1_range: tuple[float, float] = DEFAULT_C1_RANGE
    c2_range: tuple[float, float] = DEFAULT_C2_RANGE
    m_range: tuple[float, float] = DEFAULT_M_RANGE
    c1_detent: float | None = None
    select_offset: float = DEFAULT_SELECT_OFFSET
    edge: str = "reflect"
    controller = "hybrid"
    actions = "residual"
    dim = 4

    def __post_init__(self) -> None:
        r = check_positive("residual_scale", self.residual_scale)
        if not RESIDUAL_SCALE_RANGE[0] <= r <= RESIDUAL_SCALE_RANGE[1]:
            raise ValueError(f"residual_scale must lie in [{RESIDUAL_SCALE_RANGE[0]}, {RESIDUAL_SCALE_RANGE[1]}], "
                             f"got {self.residual_scale!r}")
        object.__setattr__(self, "residual_scale", r)
        object.__setattr__(self, "select_offset", check_select_offset(self.select_offset))
        check_edge(self.edge)
        for name, rule in (("c1_range", self.rule_c1), ("c2_range", K2_FACTOR), ("m_range", M_FACTOR)):
            lo, hi = check_range(name, getattr(self, name))
            if not lo <= rule <= hi:
                raise ValueError(f"{name} must contain the rule's coefficient {rule:.6g} for actions='residual', "
                                 f"got {getattr(self, name)!r}")
            object.__setattr__(self, name, (lo, hi))
        object.__setattr__(self, "_rule", self.rule_coefficients)
        object.__setattr__(self, "_detent", self._check_detent())

    def _check_detent(self) -> float | None:
        """The detent's c1 as the absolute map applies it, or None; checked against the reach."""
        if self.c1_detent is None:
            return None
        c = check_positive("c1_detent", self.c1_detent)
        lo, hi = self._rule["c1"], self._rule["c1"] * self.residual_scale
        if not (lo < c < hi and self.c1_range[0] <= c <= self.c1_range[1]):
            raise ValueError(f"c1_detent must lie in ({lo:.6g}, {hi:.6g}) (between the rule's c1 and residual_scale "
                             f"times it) and in c1_range, got {self.c1_detent!r}")
        return self._as_applied(SuperTwisting(c, K2_FACTOR))["c1"]

    def _as_applied(self, controller) -> dict[str, float]:
        """The coefficients of ``controller`` (at delta = Delta = 1) as the absolute hybrid map applies
        them: through its float32 action, so that a residual action applies them bit for bit."""
        amap = ActionMap("hybrid", self.c1_range, self.c2_range, self.m_range)
        c = amap.coefficients(np.asarray(amap.gains_to_action(controller, 1.0, 1.0), dtype=float))
        return {k: float(v) for k, v in c.items() if k in ("c1", "c2", "m")}

    @property
    def space(self) -> spaces.Box:
        return spaces.Box(-1.0, 1.0, shape=(self.dim,), dtype=np.float32)

    @property
    def rule_coefficients(self) -> dict[str, float]:
        """The rule's ``c1``, ``c2``, ``m`` as the absolute hybrid map applies them (float32 action)."""
        sta = self._as_applied(SuperTwisting(self.rule_c1, K2_FACTOR))
        return {"c1": sta["c1"], "c2": sta["c2"], "m": self._as_applied(FirstOrderSMC(M_FACTOR))["m"]}

    def _coef(self, a, name: str, rng) -> np.ndarray:
        rule = self._rule[name]
        a = np.asarray(a, dtype=float)
        b = RESIDUAL_DEADBAND
        u = math.log(rule) + np.sign(a) * np.maximum(np.abs(a) - b, 0.0) / (1.0 - b) * math.log(self.residual_scale)
        if name == "c1" and self._detent is not None:
            u = np.where(a > 0, self._detent_log_c1(a), u)
        lo, hi = math.log(rng[0]), math.log(rng[1])
        if self.edge == "reflect":
            c = np.where(np.abs(a) <= b, rule, np.exp(_reflect(u, lo, hi)))
        else:  # beyond an edge, the edge; the rule's own coefficient where the rule sits on it
            c = np.where(np.abs(a) <= b, rule, np.exp(np.clip(u, lo, hi)))
            on_lo, on_hi = rule <= rng[0] * (1 + _ON_EDGE), rule >= rng[1] * (1 - _ON_EDGE)
            c = np.where(((u <= lo) & on_lo) | ((u >= hi) & on_hi), rule, c)
        if name == "c1" and self._detent is not None:  # exactly the detent's coefficient on its band
            c = np.where((a >= DETENT_BAND[0]) & (a <= DETENT_BAND[1]), self._detent, c)
        return c

    def _detent_log_c1(self, a: np.ndarray) -> np.ndarray:
        """ln c1 of positive actions with the second detent (piecewise log-linear through DETENT_BAND;
        docs/env.md)."""
        (d0, d1), b = DETENT_BAND, RESIDUAL_DEADBAND
        lr, ld, lt = math.log(self._rule["c1"]), math.log(self._detent), math.log(self._rule["c1"] * self.residual_scale)
        below = lr + (a - b) / (d0 - b) * (ld - lr)
        above = ld + (a - d1) / (1.0 - d1) * (lt - ld)
        return np.where(a < d0, below, np.where(a > d1, above, ld))

    def coefficients(self, action, rule_sta=None) -> dict[str, np.ndarray]:
        """Actions ``(..., 4)`` (clipped into [-1, 1]) at conditions where the rule picks STA
        (``rule_sta``, bool, broadcast against the actions' leading shape) -> ``sta``, ``c1``, ``c2``, ``m``."""
        if rule_sta is None:
            raise ValueError("rule_sta: residual actions need the rule's family at the condition")
        a = clipped_action(action, self.dim)
        offset = np.where(np.asarray(rule_sta, bool), self.select_offset, -self.select_offset)
        return {"sta": a[..., 0] + offset >= 0, "c1": self._coef(a[..., 1], "c1", self.c1_range),
                "c2": self._coef(a[..., 2], "c2", self.c2_range), "m": self._coef(a[..., 3], "m", self.m_range)}

    def action_to_gains(self, action, delta: float, Delta: float, rule_sta=None) -> FirstOrderSMC | SuperTwisting:
        """The controller that ``action`` applies at bounds ``delta``, ``Delta``."""
        delta, Delta = check_positive("delta", delta), check_positive("Delta", Delta)
        c = self.coefficients(np.asarray(action, dtype=float).reshape(self.dim), bool(rule_sta))
        if bool(c["sta"]):
            return SuperTwisting(float(c["c1"]) * math.sqrt(Delta), float(c["c2"]) * Delta)
        return FirstOrderSMC(float(c["m"]) * delta)

    def _to_action(self, c: float, name: str, rng, what: str) -> float:
        if not (math.isfinite(c) and c > 0):
            raise ValueError(f"{what} must be finite and > 0, got {c!r}")
        # a coefficient outside the box is applied at its edge; where the rule sits on an edge, the
        # branch pointing into the box (the reflection's other image gives the same gains)
        c = min(max(c, rng[0]), rng[1])
        if name == "c1" and self._detent is not None and c > self._rule["c1"]:
            return self._detent_action(c)
        x = math.log(c / self._rule[name]) / math.log(self.residual_scale)
        b = RESIDUAL_DEADBAND
        return float(np.clip(0.0 if x == 0 else math.copysign(b + (1 - b) * abs(x), x), -1.0, 1.0))

    def _detent_action(self, c: float) -> float:
        """The positive a_c1 applying ``c`` with the second detent (the band's centre for the detent's c1)."""
        (d0, d1), b = DETENT_BAND, RESIDUAL_DEADBAND
        lr, ld, lt = math.log(self._rule["c1"]), math.log(self._detent), math.log(self._rule["c1"] * self.residual_scale)
        u = math.log(c)
        if abs(u - ld) <= 1e-9:  # the detent's design (up to the rounding of k1 / sqrt(Delta))
            return 0.5 * (d0 + d1)
        a = b + (u - lr) / (ld - lr) * (d0 - b) if u < ld else d1 + (u - ld) / (lt - ld) * (1.0 - d1)
        return float(min(a, 1.0))

    def gains_to_action(self, controller, delta: float, Delta: float, rule_sta=None) -> np.ndarray:
        """An action applying ``controller`` (inverse of :meth:`action_to_gains`; coefficients beyond
        the residual's reach map to the edge); the unused family's entries are 0 (the rule's)."""
        delta, Delta = check_positive("delta", delta), check_positive("Delta", Delta)
        if rule_sta is None:
            raise ValueError("rule_sta: residual actions need the rule's family at the condition")
        if isinstance(controller, SuperTwisting):
            return self._action(True, controller.k1, controller.k2, 0.0, delta, Delta, rule_sta)
        if isinstance(controller, FirstOrderSMC):
            return self._action(False, 0.0, 0.0, controller.M, delta, Delta, rule_sta)
        raise ValueError(f"controller must be SuperTwisting or FirstOrderSMC, got {controller!r}")

    def gains_to_actions(self, sta, k1, k2, M, delta, Delta, rule_sta=None) -> np.ndarray:
        """:meth:`gains_to_action` for N controllers at once (arrays broadcast to N, as
        :meth:`ActionMap.gains_to_actions <chatter_gym.envs.ActionMap.gains_to_actions>`): ``(N, 4)``
        float32, row by row the scalar map's."""
        if rule_sta is None:
            raise ValueError("rule_sta: residual actions need the rule's family at the condition")
        cols = np.broadcast_arrays(np.asarray(sta, bool), *(np.asarray(x, dtype=float) for x in (k1, k2, M)),
                                   *(np.asarray(x, dtype=float) for x in (delta, Delta)), np.asarray(rule_sta, bool))
        rows = zip(*(np.atleast_1d(c).ravel().tolist() for c in cols))
        return np.stack([self._action(s, a, b, m, check_positive("delta", d), check_positive("Delta", D), r)
                         for s, a, b, m, d, D, r in rows]).reshape(-1, self.dim)

    def _action(self, sta: bool, k1: float, k2: float, M: float, delta: float, Delta: float, rule_sta) -> np.ndarray:
        a = np.zeros(self.dim)
        if sta:
            a[0] = 0.0 if rule_sta else 1.0
            a[1] = self._to_action(k1 / math.sqrt(Delta), "c1", self.c1_range, "k1")
            a[2] = self._to_action(k2 / Delta, "c2", self.c2_range, "k2")
        else:
            a[0] = -1.0 if rule_sta else 0.0
            a[3] = self._to_action(M / delta, "m", self.m_range, "M")
        return a.astype(np.float32)

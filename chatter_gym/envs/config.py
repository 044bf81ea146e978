"""Validated constructor arguments of ``Chattering-v0``, shared by the single and the vector env.

:class:`EnvConfig`'s fields are the env's keyword arguments: :func:`env_signature` builds the
signature that ``help()`` and IDEs show for :class:`~chatter_gym.envs.ChatteringEnv` and
:class:`~chatter_gym.envs.ChatteringVectorEnv` from them, so the two cannot drift apart.
"""

from __future__ import annotations

import inspect
from dataclasses import MISSING, dataclass, field, fields

import numpy as np
from gymnasium import spaces

from ..validation import check_int as _int_at_least
from ..designs import HB_AMPLITUDE_C1, K2_FACTOR
from ..validation import check_positive
from .conditions import DEFAULT_RANGES, ConditionSampler
from .residual import DEFAULT_RESIDUAL_SCALE, DEFAULT_SELECT_OFFSET, ResidualActionMap, check_edge, check_select_offset
from .spaces import CONTROLLERS, DEFAULT_C1_RANGE, DEFAULT_C2_RANGE, DEFAULT_M_RANGE, ActionMap

__all__ = ["EnvConfig", "OBSERVATIONS", "ACTIONS", "STUDY_OPTIONS", "UnknownEnvArgument", "make_config",
           "env_signature"]

OBSERVATIONS = ("full", "measured")
#: How an action sets the gains: ``"absolute"`` (:class:`ActionMap`, any family) or ``"residual"``
#: (a bounded correction of the HB design for the reward, :mod:`chatter_gym.envs.residual`; hybrid only).
ACTIONS = ("absolute", "residual")
#: The spelling of ``controller="hybrid", actions="residual"`` in recorded env arguments (saved reports).
_LEGACY_RESIDUAL = "residual"
#: Options of the learned-schedules study (``studies/learned_schedules``): documented together, kept as
#: keywords because saved configs use them; the defaults are the registered ids' behaviour.
STUDY_OPTIONS = ("residual_scale", "residual_detent", "residual_select_offset", "residual_edge", "critic_phase")


class UnknownEnvArgument(TypeError, ValueError):
    """An env argument that does not exist (a ``TypeError`` as Python's own, and a ``ValueError`` as the
    project's bad-input convention, so either ``except`` catches it)."""


def make_config(**kwargs) -> EnvConfig:
    """:class:`EnvConfig` of ``kwargs``; an unknown name raises :class:`UnknownEnvArgument` naming it."""
    valid = [f.name for f in fields(EnvConfig) if f.init]
    unknown = sorted(set(kwargs) - set(valid))
    if unknown:
        raise UnknownEnvArgument(f"unknown env argument(s) {unknown}; valid arguments are {valid} and render_mode")
    return EnvConfig(**kwargs)


def env_signature(*leading: inspect.Parameter) -> inspect.Signature:
    """The env's signature: ``leading`` parameters, then every :class:`EnvConfig` field as a keyword-only
    parameter with its default and annotation (the ``__signature__`` of the envs' ``__init__``)."""
    params = [inspect.Parameter("self", inspect.Parameter.POSITIONAL_OR_KEYWORD), *leading]
    for f in fields(EnvConfig):
        if f.init:
            default = f.default if f.default is not MISSING else f.default_factory()
            params.append(inspect.Parameter(f.name, inspect.Parameter.KEYWORD_ONLY, default=default,
                                            annotation=f.type))
    return inspect.Signature(params)


@dataclass(frozen=True)
class EnvConfig:
    """All constructor arguments of :class:`~chatter_gym.envs.ChatteringEnv` (documented there).

    :data:`STUDY_OPTIONS` are the study's switches; ``action_map`` (the map from actions to gains) and
    ``sampler`` (the conditions' distribution) are derived from the others.
    """

    controller: str = "sta"
    actions: str = "absolute"
    observation: str = "full"
    mu_range: tuple[float, float] = DEFAULT_RANGES["mu"]
    alpha_range: tuple[float, float] = DEFAULT_RANGES["alpha"]
    Omega_range: tuple[float, float] = DEFAULT_RANGES["Omega"]
    drift: float = 0.0
    disturbance_scale: float = 1.0
    w_amplitude: float = 1.0
    w_power: float = 1.0
    c1_range: tuple[float, float] = DEFAULT_C1_RANGE
    c2_range: tuple[float, float] = DEFAULT_C2_RANGE
    m_range: tuple[float, float] = DEFAULT_M_RANGE
    periods: int = 16
    settle_periods: int = 6
    steps_per_period: int = 32
    steps_per_disturbance_period: int = 16
    sigma_bound: float = 1e3
    divergence_penalty: float = 20.0
    residual_scale: float = DEFAULT_RESIDUAL_SCALE
    residual_detent: bool = False
    residual_select_offset: float = DEFAULT_SELECT_OFFSET
    residual_edge: str = "reflect"
    critic_phase: bool = False
    action_map: ActionMap | ResidualActionMap = field(init=False, repr=False, compare=False)
    sampler: ConditionSampler = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.observation not in OBSERVATIONS:
            raise ValueError(f"observation must be one of {OBSERVATIONS}, got {self.observation!r}")
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 - frozen dataclass
        if self.controller == _LEGACY_RESIDUAL:  # recorded env arguments: the hybrid family, residual actions
            set_("controller", "hybrid")
            set_("actions", "residual")
        if self.controller not in CONTROLLERS:
            raise ValueError(f"controller must be one of {CONTROLLERS}, got {self.controller!r}")
        if self.actions not in ACTIONS:
            raise ValueError(f"actions must be one of {ACTIONS}, got {self.actions!r}")
        if self.actions == "residual" and self.controller != "hybrid":
            raise ValueError(f"actions='residual' needs controller='hybrid' (residual actions correct a rule that "
                             f"picks STA or FOSMC), got controller={self.controller!r}; use controller='hybrid', "
                             f"actions='residual'")
        set_("action_map", ActionMap(self.controller, self.c1_range, self.c2_range, self.m_range))
        set_("sampler", ConditionSampler(self.mu_range, self.alpha_range, self.Omega_range, self.drift))
        for k in ("c1_range", "c2_range", "m_range"):
            set_(k, getattr(self.action_map, k))
        for k in ("mu_range", "alpha_range", "Omega_range", "drift"):
            set_(k, getattr(self.sampler, k))
        scale = check_positive("disturbance_scale", self.disturbance_scale, allow_zero=True)
        if scale > 1.0:
            raise ValueError(f"disturbance_scale must lie in [0, 1] (F within the designer's bounds), "
                             f"got {self.disturbance_scale!r}")
        set_("disturbance_scale", scale)
        wa = check_positive("w_amplitude", self.w_amplitude, allow_zero=True)
        wp = check_positive("w_power", self.w_power, allow_zero=True)
        if wa + wp == 0:
            raise ValueError("w_amplitude and w_power must not both be 0")
        set_("w_amplitude", wa)
        set_("w_power", wp)
        set_("periods", _int_at_least("periods", self.periods, 4))
        set_("settle_periods", _int_at_least("settle_periods", self.settle_periods, 0))
        if self.periods - self.settle_periods < 3:
            raise ValueError(f"settle_periods must be <= periods - 3 = {self.periods - 3} (at least 3 "
                             f"measured periods), got {self.settle_periods}")
        set_("steps_per_period", _int_at_least("steps_per_period", self.steps_per_period, 8))
        set_("steps_per_disturbance_period",
             _int_at_least("steps_per_disturbance_period", self.steps_per_disturbance_period, 8))
        set_("sigma_bound", check_positive("sigma_bound", self.sigma_bound))
        pen = check_positive("divergence_penalty", self.divergence_penalty, allow_zero=True)
        set_("divergence_penalty", pen)
        for k in ("residual_detent", "critic_phase"):
            if not isinstance(getattr(self, k), (bool, np.bool_)):
                raise ValueError(f"{k} must be True or False, got {getattr(self, k)!r}")
        set_("critic_phase", bool(self.critic_phase))
        if self.actions == "residual":
            from ..hb.reward import sta_hb_reward_c1

            c1 = sta_hb_reward_c1(wa, wp, K2_FACTOR, tuple(self.c1_range))
            detent = HB_AMPLITUDE_C1 if self.residual_detent else None  # the mu* rule's STA c1
            set_("action_map", ResidualActionMap(c1, self.residual_scale, self.c1_range, self.c2_range, self.m_range,
                                              c1_detent=detent, select_offset=self.residual_select_offset,
                                              edge=self.residual_edge))
        else:
            check_positive("residual_scale", self.residual_scale)
            check_select_offset(self.residual_select_offset)
            check_edge(self.residual_edge)
        set_("residual_scale", float(self.residual_scale))
        set_("residual_detent", bool(self.residual_detent))
        set_("residual_select_offset", float(self.residual_select_offset))

    @property
    def obs_dim(self) -> int:
        extra = 2 if self.critic_phase else 0  # for a critic only: the disturbance phase (sin, cos)
        if self.observation == "full":
            return 3 + extra
        # A, w, P, action, delta, Delta (+ mu_hat, applied and base family under residual actions)
        return 5 + self.action_map.dim + (3 if self.actions == "residual" else 0) + extra

    @property
    def observation_space(self) -> spaces.Box:
        return spaces.Box(-1.0, 1.0, shape=(self.obs_dim,), dtype=np.float32)

    @property
    def action_space(self) -> spaces.Box:
        return self.action_map.space

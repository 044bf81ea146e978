r"""``Chattering-v0``: gain scheduling of a sliding-mode controller against chattering."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from .config import make_config
from .core import ChatteringCore
from .render import render_interval

__all__ = ["ChatteringEnv"]


class ChatteringEnv(gym.Env):
    r"""Gain scheduling of a sliding-mode controller on paper 000's loop.

    ## Description

    The plant :math:`\dot x = \bar u + F` (000 eq. 1) is driven through the actuator
    :math:`\bar u = u/(\mu s + 1)^2` (eq. 5) by a sliding-mode controller on :math:`\sigma = x`,
    with the matched disturbance :math:`F = s_F\,\alpha\sin(\Omega t + \phi)` (eq. 2;
    ``disturbance_scale`` :math:`s_F = 1` by default). The actuator makes the sliding mode
    *chatter*. The operating condition :math:`(\mu, \alpha, \Omega)` changes from episode to
    episode; at each decision step the agent sets the controller gains for the next interval.
    The designer knows the bounds :math:`\delta = \alpha \ge |F|` and :math:`\Delta = \alpha\Omega
    \ge |\dot F|`. The physics is :class:`~chatter_gym.sim.LoopBatch` (event-located RK4).

    ``controller="sta"``: super-twisting, :math:`u = -k_1|\sigma|^{1/2}\mathrm{sign}\,\sigma + v`,
    :math:`\dot v = -k_2\,\mathrm{sign}\,\sigma` (eq. 4). ``"fosmc"``: relay
    :math:`u = -M\,\mathrm{sign}\,\sigma` (eq. 3). ``"hybrid"``: each step the agent also picks one
    of the two (000's question of when to substitute one for the other); entering FOSMC sets
    :math:`v = 0`, so STA restarts its integrator from 0. ``"residual"``: the ``"hybrid"`` physics
    with each action a bounded correction of ``hb_reward_rule``'s design (the HB design for this
    reward, :mod:`chatter_gym.hb.reward`); the zero action is that design
    (:class:`~chatter_gym.envs.residual.ResidualActionMap`; registered as ``ChatteringResidual-v0``;
    with ``residual_detent=True`` a second exact detent of :math:`a_{c1}` applies the :math:`\mu^*`
    rule's :math:`c_1 = 2.127`, so both reference rules are exact actions: ``ChatteringResidualDetent-v0``).
    With ``observation="measured"`` the true :math:`\mu` is hidden, so the base of ``"residual"``
    actions is ``hb_identify``'s design instead: after each interval the env inverts HB for the gains
    just applied (:func:`chatter_gym.hb.identify.estimate_mu`, from the measured frequency) and takes
    ``hb_reward_rule``'s family at that :math:`\hat\mu` and the current bounds; the zero action is
    then the ``hb_identify`` baseline, bit for bit (``ChatteringMeasuredResidual-v0``).

    **Decision interval.** One step simulates :math:`T = 16\,T_c` (``periods``), where
    :math:`T_c = 2\pi\sqrt2\,\mu` is the HB chattering period at the amplitude-optimal gains
    (:func:`~chatter_gym.hb.design_sta`), and measures over the last 10 periods (``settle_periods
    = 6`` are discarded: the orbit re-settles after a gain change within a few periods). The state
    carries over between steps. Scaling with :math:`T_c` keeps the cost per step independent of
    the condition (no fixed number of disturbance periods: at :math:`\Omega\mu = 10^{-3}` that
    would be ~1000 chattering periods). Step size :math:`\min(T_c/32, 2\pi/\Omega/16)`
    (``steps_per_period``, ``steps_per_disturbance_period``): about 512 steps per decision; against
    400 and 400 the reward changes by ~1e-4 (median; <2e-2 in 47 of 48 random steps;
    one outlier of 0.13 that 64/32 reproduces, i.e. trajectory sensitivity, not resolution;
    ``python benchmarks/bench_env.py --accuracy``).

    ## Action Space

    ``Box(-1, 1, (d,), float32)``; each component maps on a log scale to a coefficient,
    :math:`c = c_{lo}(c_{hi}/c_{lo})^{(a+1)/2}` (:class:`~chatter_gym.envs.ActionMap`; inverse
    :meth:`~chatter_gym.envs.ActionMap.gains_to_action`). Actions are clipped into the box.

    | controller | index | gain                          | default range of c |
    |------------|-------|-------------------------------|--------------------|
    | sta        | 0, 1  | k1 = c1 sqrt(Delta), k2 = c2 Delta | c1 in [0.5, 8], c2 in [0.25, 8] |
    | fosmc      | 0     | M = m delta                   | m in [0.25, 8]     |
    | hybrid     | 0     | STA if a0 >= 0 else FOSMC     |                    |
    | hybrid     | 1-3   | c1, c2, m as above            |                    |
    | residual   | 0     | the rule's family, overridden if a0 is beyond +-1/2 the other way | |
    | residual   | 1-3   | c = c_rule r^(a) (dead band 0.25, reflected at the box edges) | r = residual_scale (2) |
    | residual, detent | 1 | as above for a <= 0.25; a in [0.4, 0.65]: c1 = 2.127 exactly (the mu* rule's) | |

    The ranges contain Levant's (1.5, 1.1), the HB-optimal (2.127 or 1.504, 1.1), the classical
    M = 1.1 delta, and non-robust designs k2 < Delta, M < delta.

    ## Observation Space

    ``Box(-1, 1, float32)``; every entry is :math:`\tanh((\log_{10}x - c)/s)` with fixed (c, s)
    (:data:`~chatter_gym.envs.spaces.OBS_SCALES`), independent of the sampling ranges.

    | mode     | index | quantity x                                         | (c, s)      |
    |----------|-------|----------------------------------------------------|-------------|
    | full     | 0     | mu [s]                                             | (-2, 1)     |
    | full     | 1     | delta = alpha                                      | (0, 0.5)    |
    | full     | 2     | Delta = alpha Omega [1/s]                          | (1, 1.5)    |
    | measured | 0     | amplitude sup abs(sigma), last interval            | (-3, 2)     |
    | measured | 1     | chattering frequency [rad/s] (0 if none)           | (1.5, 1.5)  |
    | measured | 2     | power mean (dsigma/dt)^2                           | (-2, 3)     |
    | measured | 3...  | previous action (as applied, clipped), d entries   | identity    |
    | measured | 3 + d | delta = alpha (the designer's bound)               | (0, 0.5)    |
    | measured | 4 + d | Delta = alpha Omega                                | (1, 1.5)    |
    | measured, residual | 5 + d | mu_hat [s], the base's estimate (see Description) | (-2, 1) |
    | measured, residual | 6 + d | family applied in the last interval: +1 STA, -1 FOSMC | identity |
    | measured, residual | 7 + d | the base's family for the next action: +1 STA, -1 FOSMC | identity |
    | any, critic_phase | last 2 | sin, cos of the disturbance phase Omega t + phi where the next interval starts | identity |

    ``critic_phase=True`` appends the last pair: state a deployed controller cannot measure (F is
    unknown to it), meant for an asymmetric actor-critic whose actor ignores it (Pinto et al. 2018;
    :class:`agents.asymmetric.AsymmetricActorCriticPolicy`). Over one interval at small
    :math:`\mu\Omega` the disturbance barely turns, so the phase sets most of the reward's spread
    between episodes; a critic that sees it removes that spread from the actor's advantages.

    ## Rewards

    .. math:: r = -w_A\ln\frac{\max(A, \epsilon A_{ref})}{A_{ref}} - w_P\ln\frac{\max(P, \epsilon P_{ref})}{P_{ref}},
              \qquad \epsilon = 10^{-9},

    with :math:`A = \sup|\sigma|` and :math:`P` the mean of :math:`\dot\sigma^2` over whole
    chattering periods of the measured part (``"amplitude"``, ``"power"`` of
    :mod:`chatter_gym.sim.metrics`); :math:`A_{ref}` is the HB amplitude at the amplitude-optimal STA
    gains and :math:`P_{ref}` the HB power at the power-optimal ones (:math:`k_2 = 1.1\Delta`,
    000 Remarks 2-3), for the current condition, whatever the controller family. Each term is 0
    "as predicted for its HB-optimal design"; with both weights the HB designs themselves score
    below 0 (neither minimises both). ``w_amplitude = w_power = 1`` by default. On divergence
    :math:`r = -`\ ``divergence_penalty`` (20).

    ## Starting State

    Conditions are drawn log-uniformly: :math:`\mu \in [10^{-3}, 10^{-1}]`, :math:`\alpha \in
    [0.5, 2]`, :math:`\Omega \in [1, 100]`, phase :math:`\phi \in [0, 2\pi)`. The state is
    :math:`\sigma_0 = \pm[0.5, 2] A_{ref}`, actuator at rest, :math:`v_0 = -F(0)` (STA); reset
    then runs one (measured) warm-up interval with the classical gains (STA 1.5, 1.1; FOSMC 1.1),
    so the first observation carries a measurement and the first decision starts in chattering.
    ``reset(options=...)`` pins any of ``mu``, ``alpha``, ``Omega``, ``phase``, ``sigma0``.

    ## Episode End

    Truncation after ``max_episode_steps`` = 20 decisions (TimeLimit; never a termination).
    Termination with ``info["diverged"] = True`` if the state is not finite, a state component
    exceeds 1e12, or :math:`\sup|\sigma|` over the measured part or the final :math:`|\sigma|`
    exceeds ``sigma_bound`` = 1e3 (chattering amplitudes in the default ranges are below 20).

    ## Arguments

    ``controller`` ("sta"), ``observation`` ("full"), ``mu_range``, ``alpha_range``,
    ``Omega_range``, ``drift`` (0: std of the per-step log random walk of mu, alpha, Omega,
    reflected at the range edges), ``disturbance_scale`` (1, in [0, 1]: F below the bounds;
    0 is HB's nominal case), ``w_amplitude``, ``w_power``, ``c1_range``, ``c2_range``,
    ``m_range``, ``periods`` (16), ``settle_periods`` (6), ``steps_per_period`` (32),
    ``steps_per_disturbance_period`` (16), ``sigma_bound`` (1e3), ``divergence_penalty`` (20),
    ``residual_scale`` (2, in [1.01, 100]: the largest factor of a ``"residual"`` correction),
    ``residual_detent`` (False: the second detent of ``"residual"`` actions; ignored by the other families),
    ``residual_select_offset`` (0.5, in (0, 1): how far beyond 0 the family action must go the other
    way to override the base's family; ignored by the other families),
    ``critic_phase`` (False: append the disturbance phase for a critic, see Observation Space),
    ``residual_edge`` ("reflect"; "clip": a ``"residual"`` correction beyond an edge of the box is
    clipped to it, and where the rule sits on that edge it keeps the rule's coefficient exactly),
    ``render_mode`` (None, "rgb_array", "human"). Invalid values raise ``ValueError`` naming the
    argument and its valid range.

    ``info``: amplitude, frequency, power (measured); sta, k1, k2, M (gains applied); mu, alpha,
    Omega, delta, Delta (condition); A_ref, P_ref (HB references); reward_amplitude, reward_power;
    diverged, oscillating, robust (k2 > Delta or M > delta); t (simulated time).

    ## Version History

    * v0: initial version. Issue 10 appended delta, Delta to the ``"measured"`` observation (no
      model had been trained on it; the ``"full"`` observation is unchanged). Issue 10 added
      ``controller="residual"`` and ``residual_scale`` (the other families are unchanged), then
      ``residual_detent`` (default False: ``ChatteringResidual-v0``'s actions keep their meaning;
      ``ChatteringResidualDetent-v0`` is the same env with it True). Issue 10 then gave
      ``controller="residual"`` with ``observation="measured"`` (previously allowed, never
      registered or trained on) the base ``hb_identify`` and three more observation entries
      (``ChatteringMeasuredResidual-v0``), and added ``residual_select_offset`` (default 0.5: the
      registered ids' actions keep their meaning). Issue 10 added ``critic_phase`` (default False:
      every registered id's observation is unchanged) and ``residual_edge`` (default "reflect": the
      registered ids' actions keep their meaning).

    ## Example

    >>> import gymnasium as gym, chatter_gym
    >>> from chatter_gym.params import SuperTwisting
    >>> env = gym.make("Chattering-v0", controller="sta")
    >>> obs, info = env.reset(seed=0, options={"mu": 0.01, "alpha": 1.0, "Omega": 10.0})
    >>> a = env.unwrapped.gains_to_action(SuperTwisting.classical(10.0))
    >>> obs, reward, terminated, truncated, info = env.step(a)
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 4}

    def __init__(self, render_mode: str | None = None, **kwargs: Any):
        self.config = make_config(**kwargs)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, "
                             f"got {render_mode!r}")
        self.render_mode = render_mode
        self.action_space = self.config.action_space
        self.observation_space = self.config.observation_space
        self.action_map = self.config.actions
        self._core = ChatteringCore(self.config, 1, record=render_mode is not None)
        self._info: dict = {}
        self._render_state: dict = {}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._core.rngs[0] = self.np_random
        self._core.begin_reset([0], options)
        self._core.advance(np.ones(1, bool))
        _, _, info = self._core.outcome([0])
        self._info = {k: v[0].item() for k, v in info.items()}
        return self._core.observe([0])[0], dict(self._info)

    def step(self, action):
        if self._core.batch is None:
            raise RuntimeError("call reset() before step()")
        self._core.apply_actions([0], np.asarray(action, dtype=float)[None])
        self._core.advance(np.ones(1, bool))
        reward, term, info = self._core.outcome([0])
        self._info = {k: v[0].item() for k, v in info.items()}
        if self.render_mode == "human":
            self.render()
        return self._core.observe([0])[0], float(reward[0]), bool(term[0]), False, dict(self._info)

    def gains_to_action(self, controller) -> np.ndarray:
        """Action applying ``controller`` at the current condition (for baselines)."""
        return self.action_map.gains_to_action(controller, self._core.alpha[0],
                                               self._core.alpha[0] * self._core.Omega[0], **self._core.rule_of(0))

    def action_to_gains(self, action):
        """Controller that ``action`` applies at the current condition."""
        return self.action_map.action_to_gains(action, self._core.alpha[0],
                                               self._core.alpha[0] * self._core.Omega[0], **self._core.rule_of(0))

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array'")
            return None
        return render_interval(self._core.last_record, self._info, self.render_mode, self._render_state)

    def close(self):
        fig = self._render_state.pop("fig", None)
        if fig is not None and self.render_mode == "human":
            import matplotlib.pyplot as plt

            plt.close(fig)

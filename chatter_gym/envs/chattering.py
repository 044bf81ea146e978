r"""``Chattering-v0``: gain scheduling of a sliding-mode controller against chattering."""

from __future__ import annotations

import inspect
from typing import Any

import gymnasium as gym
import numpy as np

from .config import env_signature, make_config
from .core import ChatteringCore
from .render import render_interval

__all__ = ["ChatteringEnv"]


class ChatteringEnv(gym.Env):
    r"""Gain scheduling of a sliding-mode controller against chattering (paper 000's loop).

    ## Description

    The plant :math:`\dot x = \bar u + F` is driven through the actuator :math:`\bar u = u/(\mu s + 1)^2`
    by a sliding-mode controller on :math:`\sigma = x`, with the matched disturbance
    :math:`F = s_F\,\alpha\sin(\Omega t + \phi)` (``disturbance_scale`` :math:`s_F`). The actuator makes
    the sliding mode chatter. The condition :math:`(\mu, \alpha, \Omega)` changes between episodes; the
    designer knows the bounds :math:`\delta = \alpha \ge |F|`, :math:`\Delta = \alpha\Omega \ge |\dot F|`.
    Each step sets the gains, simulates :math:`T = ` ``periods`` :math:`\cdot\,T_c` with
    :math:`T_c = 2\sqrt2\,\pi\mu` (the HB period at the amplitude-optimal gains) and measures after
    ``settle_periods``; the state carries over. ``controller="sta"``:
    :math:`u = -k_1|\sigma|^{1/2}\mathrm{sign}\,\sigma + v`, :math:`\dot v = -k_2\,\mathrm{sign}\,\sigma`;
    ``"fosmc"``: :math:`u = -M\,\mathrm{sign}\,\sigma`; ``"hybrid"``: each step also picks one of the two
    (entering FOSMC sets :math:`v = 0`). ``actions="residual"`` (hybrid only): each action corrects
    ``hb_reward_rule``'s design, or ``hb_identify``'s under ``observation="measured"``; the zero action
    is that design (:mod:`chatter_gym.envs.residual`). Physics: :class:`~chatter_gym.sim.LoopBatch`.

    ## Action Space

    ``Box(-1, 1, (d,), float32)``, clipped; absolute actions map on a log scale, :math:`c = c_{lo}
    (c_{hi}/c_{lo})^{(a+1)/2}`, to :math:`k_1 = c_1\sqrt\Delta`, :math:`k_2 = c_2\Delta`, :math:`M = m\,\delta`.

    | controller, actions | d | entries                        | default range of c                     |
    |---------------------|---|--------------------------------|----------------------------------------|
    | sta                 | 2 | c1, c2                         | c1 in [0.5, 8], c2 in [0.25, 8]        |
    | fosmc               | 1 | m                              | m in [0.25, 8]                         |
    | hybrid              | 4 | STA iff a0 >= 0; c1, c2, m     | as above                               |
    | hybrid, residual    | 4 | family, c1, c2, m around the rule | rule's c times r^(+-1) at most (r = 2) |

    ## Observation Space

    ``Box(-1, 1, (n,), float32)``; each entry is :math:`\tanh((\log_{10}x - c)/s)` with fixed (c, s)
    (:data:`~chatter_gym.envs.OBS_SCALES`), or the entry itself (actions, families as +-1).

    | observation | n             | entries                                                        |
    |-------------|---------------|----------------------------------------------------------------|
    | full        | 3             | mu [s], delta, Delta [1/s]                                     |
    | measured    | 5 + d         | amplitude, frequency [rad/s], power of the last interval, previous action (d), delta, Delta |
    | measured, residual | 8 + d  | as measured, then mu_hat [s], family applied, base's next family |
    | critic_phase=True | n + 2   | sin, cos of the disturbance phase (for a critic only)          |

    ``info``: amplitude, frequency, power; sta, k1, k2, M (applied); mu, alpha, Omega, delta, Delta;
    A_ref, P_ref; reward_amplitude, reward_power; diverged, oscillating, robust; t (simulated time).

    ## Rewards

    .. math:: r = -w_A\ln\frac{\max(A, \epsilon A_{ref})}{A_{ref}} - w_P\ln\frac{\max(P, \epsilon P_{ref})}{P_{ref}},
              \qquad \epsilon = 10^{-9},

    with :math:`A = \sup|\sigma|` and :math:`P` the mean :math:`\dot\sigma^2` over the measured periods,
    :math:`A_{ref}`, :math:`P_{ref}` the HB amplitude and power of the amplitude- and power-optimal STA at
    the condition. :math:`r \le (w_A + w_P)\ln(1/\epsilon) \approx 41.4`, unbounded below;
    :math:`r = -` ``divergence_penalty`` on divergence.

    ## Starting State

    :math:`\mu`, :math:`\alpha`, :math:`\Omega` log-uniform in ``mu_range``, ``alpha_range``,
    ``Omega_range``, :math:`\phi` uniform in :math:`[0, 2\pi)`, :math:`\sigma_0 = \pm[0.5, 2]A_{ref}`, the
    actuator at rest, :math:`v_0 = -F(0)`; then one measured warm-up interval with the classical gains
    (STA 1.5, 1.1 or FOSMC 1.1). ``reset(options=...)`` pins ``mu``, ``alpha``, ``Omega``, ``phase``, ``sigma0``.

    ## Episode End

    1. Termination: the loop diverged (``info["diverged"]``): a state not finite or above 1e12, or
       :math:`\sup|\sigma|` of the measured part or the final :math:`|\sigma|` above ``sigma_bound``.
    2. Truncation: ``max_episode_steps`` decisions (20; 40 for the measured ids; ``gymnasium.make``).

    ## Arguments

    ``render_mode`` (None, "rgb_array", "human"), then :class:`~chatter_gym.envs.EnvConfig`'s fields as
    keywords (the signature lists their defaults; docs/env.md, "Arguments"): the loop (``controller``,
    ``actions``, ``observation``), conditions (``*_range``, ``drift``, ``disturbance_scale``), reward
    (``w_*``, ``divergence_penalty``, ``sigma_bound``), action box (``c1_range``, ``c2_range``, ``m_range``),
    step (``periods``, ``settle_periods``, ``steps_per_*``) and the study options (``residual_*``,
    ``critic_phase``). Invalid values raise ``ValueError`` naming the argument.

    >>> import gymnasium as gym, numpy as np, chatter_gym
    >>> env = gym.make("Chattering-v0")
    >>> obs, info = env.reset(seed=0)
    >>> print(obs)
    [ 0.26727176 -0.27031574 -0.6071764 ]
    >>> print(f"mu {info['mu']:.5f}, alpha {info['alpha']:.4f}, Omega {info['Omega']:.4f}, k1 {info['k1']:.4f}")
    mu 0.01879, alpha 0.7268, Omega 1.2077, k1 1.4053
    >>> obs, reward, terminated, truncated, info = env.step(np.zeros(2, np.float32))  # c1 = 2, c2 = 1.41
    >>> print(f"k1 {info['k1']:.4f}, k2 {info['k2']:.4f}, reward {reward:.2f}", terminated, truncated)
    k1 1.8737, k2 1.2413, reward -0.84 False False

    ## Version History

    * v0: initial release: the dynamics, spaces and reward above and the registered ids of
      :data:`~chatter_gym.envs.VARIANTS`, under which the published models were trained and scored
      (the measured observation's delta, Delta and the residual ids came before any model used them).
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
        self.action_map = self.config.action_map
        self._core = ChatteringCore(self.config, 1, record=render_mode is not None)
        self._info: dict = {}
        self._render_state: dict = {}

    __init__.__signature__ = env_signature(
        inspect.Parameter("render_mode", inspect.Parameter.POSITIONAL_OR_KEYWORD, default=None))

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

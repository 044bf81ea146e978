r"""Feature extractors for SB3 policies on ``Chattering-v0`` (named in ``ppo.yml``: YAML holds names).

``mu_omega``: with the ``"full"`` observation :math:`(\mu, \delta, \Delta)` the env's reward depends
on the condition only through :math:`x = \mu\Delta/\delta` (``= \mu\Omega``): the gains are set
relative to the bounds and the decision interval to the chattering period, so the loop is the same
up to scaling of time and amplitude (docs/agents.md). :class:`MuOmegaFeatures` hands the policy
and value networks :math:`\log_{10}x` (affinely scaled) instead of the three squashed logs, so
the network learns a schedule over one variable and cannot tell apart conditions the reward does
not tell apart. The feature is computed from the observation alone (no model of the loop, no
HB): the learned schedule still has to find the family and the gains for every :math:`x`.

``measured_scaled`` (setting B): the same scaling applied to what a ``"measured"`` observation
holds (:class:`MeasuredScaledFeatures`).
"""

from __future__ import annotations

import gymnasium as gym
import torch
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

from chatter_gym.envs import OBS_SCALES

__all__ = ["MuOmegaFeatures", "MeasuredScaledFeatures", "FEATURE_EXTRACTORS"]

_EDGE = 1.0 - 1e-6  # float32 observations reach +-1 only far outside any training range


def _log10(o: torch.Tensor, name: str) -> torch.Tensor:
    c, s = OBS_SCALES[name]
    return c + s * torch.atanh(torch.clamp(o, -_EDGE, _EDGE))


class MuOmegaFeatures(BaseFeaturesExtractor):
    r"""``(n, 3)`` "full" observations -> ``(n, 1)``: :math:`(\log_{10}(\mu\Delta/\delta) - c)/s`.

    ``centre``, ``scale`` (default -1, 2) map the default ranges' :math:`x \in [10^{-4}, 10^2]`
    to about [-1.5, 1.5]."""

    def __init__(self, observation_space: gym.spaces.Box, centre: float = -1.0, scale: float = 2.0):
        if observation_space.shape != (3,):
            raise ValueError(f"observation_space: mu_omega needs the 'full' observation (3,), got "
                             f"{observation_space.shape}")
        super().__init__(observation_space, features_dim=1)
        self.centre, self.scale = float(centre), float(scale)

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        lx = _log10(observations[:, 0], "mu") + _log10(observations[:, 2], "Delta") - _log10(observations[:, 1], "delta")
        return ((lx - self.centre) / self.scale).unsqueeze(-1)


class MeasuredScaledFeatures(BaseFeaturesExtractor):
    r"""``"measured"`` observations -> the measurements in the loop's scale-free units, and the action.

    By the same scaling (time with :math:`\mu`, the disturbance with :math:`\delta`,
    :math:`\Delta`), :math:`A\Delta/\delta^2`, :math:`\omega\delta/\Delta` and :math:`P/\delta^2`
    depend only on :math:`\mu\Delta/\delta` and the action's coefficients, not on
    :math:`\mu, \delta, \Delta` separately. The extractor returns their scaled :math:`\log_{10}`
    (centres -2, 1, -2; scales 4, 2, 4) followed by the previous action: dimensional analysis of
    what the agent already sees, no model of the loop."""

    _SCALES = ((-2.0, 4.0), (1.0, 2.0), (-2.0, 4.0))

    def __init__(self, observation_space: gym.spaces.Box):
        n = observation_space.shape[0] if len(observation_space.shape) == 1 else 0
        if n < 6:
            raise ValueError(f"observation_space: measured_scaled needs a 'measured' observation (A, w, P, action, "
                             f"delta, Delta), got shape {observation_space.shape}")
        super().__init__(observation_space, features_dim=n - 2)

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        lA, lw, lP = (_log10(observations[:, i], k) for i, k in enumerate(("amplitude", "frequency", "power")))
        ld, lD = _log10(observations[:, -2], "delta"), _log10(observations[:, -1], "Delta")
        scaled = (lA + lD - 2 * ld, lw + ld - lD, lP - 2 * ld)
        cols = [(v - c) / s for v, (c, s) in zip(scaled, self._SCALES)]
        return torch.cat([torch.stack(cols, dim=-1), observations[:, 3:-2]], dim=-1)


#: Names usable as ``policy_kwargs.features_extractor_class`` in ``ppo.yml``.
FEATURE_EXTRACTORS = {"mu_omega": MuOmegaFeatures, "measured_scaled": MeasuredScaledFeatures}

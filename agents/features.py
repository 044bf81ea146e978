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
    r"""``(n, 3)`` "full" observations -> ``(n, 1 + 2 F)``: :math:`(\log_{10}x - c)/s` with
    :math:`x = \mu\Delta/\delta`, then :math:`\sin, \cos(2\pi f\log_{10}x)` for each of the
    ``frequencies`` :math:`f` (cycles per decade; none by default).

    ``centre``, ``scale`` (default -1, 2) map the default ranges' :math:`x \in [10^{-4}, 10^2]`
    to about [-1.5, 1.5]. Why the Fourier features (Tancik et al. 2020, "Fourier features let
    networks learn high frequency functions in low dimensional domains"): the reward is a jagged
    function of :math:`x` (the best FOSMC gain rises and falls again within 0.2 decades near
    :math:`x = 0.45`, the best family flips twice between 0.15 and 0.25), which a small tanh
    network of the one scaled input represents only with large first-layer weights."""

    def __init__(self, observation_space: gym.spaces.Box, centre: float = -1.0, scale: float = 2.0,
                 frequencies: tuple[float, ...] = ()):
        if observation_space.shape != (3,):
            raise ValueError(f"observation_space: mu_omega needs the 'full' observation (3,), got "
                             f"{observation_space.shape}")
        freq = [float(f) for f in frequencies]
        if not all(f > 0 for f in freq):
            raise ValueError(f"frequencies must be > 0 (cycles per decade), got {frequencies!r}")
        super().__init__(observation_space, features_dim=1 + 2 * len(freq))
        self.centre, self.scale = float(centre), float(scale)
        self.register_buffer("omega", 2 * torch.pi * torch.tensor(freq, dtype=torch.float32))

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        lx = _log10(observations[:, 0], "mu") + _log10(observations[:, 2], "Delta") - _log10(observations[:, 1], "delta")
        cols = [((lx - self.centre) / self.scale).unsqueeze(-1)]
        if self.omega.numel():
            phase = lx.unsqueeze(-1) * self.omega
            cols += [torch.sin(phase), torch.cos(phase)]
        return torch.cat(cols, dim=-1)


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

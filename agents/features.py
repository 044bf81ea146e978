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
holds (:class:`MeasuredScaledFeatures`). ``identified`` (setting B with residual actions around
``hb_identify``, ``ChatteringMeasuredResidual-v0``): the same, with the base's identified
:math:`\hat x = \hat\mu\Delta/\delta` as ``mu_omega`` treats :math:`x` (:class:`IdentifiedFeatures`).

``privileged``: another extractor's features plus entries only a critic may use
(:class:`PrivilegedFeatures`, for :mod:`agents.asymmetric`).
"""

from __future__ import annotations

import gymnasium as gym
import torch
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

from chatter_gym.envs import OBS_SCALES

__all__ = ["MuOmegaFeatures", "MeasuredScaledFeatures", "IdentifiedFeatures", "PrivilegedFeatures", "FEATURE_EXTRACTORS"]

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
        freq = _check_frequencies(frequencies)
        super().__init__(observation_space, features_dim=1 + 2 * len(freq))
        _set_x_features(self, centre, scale, freq)

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        lx = _log10(observations[:, 0], "mu") + _log10(observations[:, 2], "Delta") - _log10(observations[:, 1], "delta")
        return _x_features(lx, self.centre, self.scale, self.omega)


def _check_frequencies(frequencies) -> list[float]:
    freq = [float(f) for f in frequencies]
    if not all(f > 0 for f in freq):
        raise ValueError(f"frequencies must be > 0 (cycles per decade), got {frequencies!r}")
    return freq


def _set_x_features(module: torch.nn.Module, centre: float, scale: float, freq: list[float]) -> None:
    """The parameters of :func:`_x_features` on ``module`` (the Fourier frequencies as a buffer, so
    they travel with the saved policy)."""
    module.centre, module.scale = float(centre), float(scale)
    module.register_buffer("omega", 2 * torch.pi * torch.tensor(freq, dtype=torch.float32))


def _x_features(lx: torch.Tensor, centre: float, scale: float, omega: torch.Tensor) -> torch.Tensor:
    """``(log10 x - centre) / scale`` and the Fourier features of ``log10 x`` (MuOmegaFeatures)."""
    cols = [((lx - centre) / scale).unsqueeze(-1)]
    if omega.numel():
        phase = lx.unsqueeze(-1) * omega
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
        return _measured_scaled(observations, observations.shape[1] - 5)


def _measured_scaled(obs: torch.Tensor, n_action: int) -> torch.Tensor:
    """MeasuredScaledFeatures of the first ``5 + n_action`` entries (A, w, P, action, delta, Delta)."""
    lA, lw, lP = (_log10(obs[:, i], k) for i, k in enumerate(("amplitude", "frequency", "power")))
    ld, lD = _log10(obs[:, 3 + n_action], "delta"), _log10(obs[:, 4 + n_action], "Delta")
    scaled = (lA + lD - 2 * ld, lw + ld - lD, lP - 2 * ld)
    cols = [(v - c) / s for v, (c, s) in zip(scaled, MeasuredScaledFeatures._SCALES)]
    return torch.cat([torch.stack(cols, dim=-1), obs[:, 3:3 + n_action]], dim=-1)


class IdentifiedFeatures(BaseFeaturesExtractor):
    r"""``ChatteringMeasuredResidual-v0`` observations ``(n, 12)`` (A, w, P, action (4), delta, Delta,
    :math:`\hat\mu`, applied family, base family) -> :class:`MeasuredScaledFeatures` of the first nine,
    the two families (+-1), and :math:`\hat x = \hat\mu\Delta/\delta` as :class:`MuOmegaFeatures`
    treats :math:`x` (scaled :math:`\log_{10}\hat x`, its Fourier features at ``frequencies``).

    :math:`\hat\mu` is ``hb_identify``'s estimate from the last measurement (a function of what the
    agent measured, no hidden state): the base of the residual action switches family where
    :math:`\hat x` crosses the rule's threshold, so the policy sees it on the scale it acts on."""

    def __init__(self, observation_space: gym.spaces.Box, centre: float = -1.0, scale: float = 2.0,
                 frequencies: tuple[float, ...] = ()):
        if observation_space.shape != (12,):
            raise ValueError(f"observation_space: identified needs the ChatteringMeasuredResidual-v0 observation "
                             f"(12,), got {observation_space.shape}")
        freq = _check_frequencies(frequencies)
        super().__init__(observation_space, features_dim=7 + 2 + 1 + 2 * len(freq))
        _set_x_features(self, centre, scale, freq)

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        o = observations
        lx = _log10(o[:, 9], "mu") + _log10(o[:, 8], "Delta") - _log10(o[:, 7], "delta")
        return torch.cat([_measured_scaled(o, 4), o[:, 10:12], _x_features(lx, self.centre, self.scale, self.omega)],
                         dim=-1)


class PrivilegedFeatures(BaseFeaturesExtractor):
    r"""An observation whose last ``privileged`` entries only a critic may use (the env's
    ``critic_phase`` pair): ``inner``'s features of the other entries, then the privileged ones
    times the buffer ``sees_privileged`` (0 by default; 1 in the critic's extractor of
    :class:`agents.asymmetric.AsymmetricActorCriticPolicy`). With 0 the output does not depend on
    the privileged entries at all, so the actor is a function of what a deployed controller
    measures; both extractors have the same width, as SB3's separate actor and critic networks need.

    ``inner``: a name of :data:`FEATURE_EXTRACTORS` (not ``"privileged"``); ``inner_kwargs`` are its arguments."""

    def __init__(self, observation_space: gym.spaces.Box, inner: str = "mu_omega", privileged: int = 2,
                 **inner_kwargs):
        n = observation_space.shape[0] if len(observation_space.shape) == 1 else 0
        k = privileged
        if not (isinstance(k, int) and not isinstance(k, bool) and 1 <= k < n):
            raise ValueError(f"privileged must be an int in [1, {n - 1}] (entries at the end of the observation), "
                             f"got {privileged!r}")
        inner_cls = FEATURE_EXTRACTORS.get(inner) if isinstance(inner, str) else None
        if inner_cls is None or inner_cls is PrivilegedFeatures:
            raise ValueError(f"inner must be one of {sorted(set(FEATURE_EXTRACTORS) - {'privileged'})}, got {inner!r}")
        space = gym.spaces.Box(observation_space.low[:n - k], observation_space.high[:n - k],
                               dtype=observation_space.dtype)
        net = inner_cls(space, **inner_kwargs)
        super().__init__(observation_space, features_dim=net.features_dim + k)
        self.inner, self.privileged = net, k
        self.register_buffer("sees_privileged", torch.zeros(()))

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        k = self.privileged
        return torch.cat([self.inner(observations[:, :-k]), observations[:, -k:] * self.sees_privileged], dim=-1)


#: Names usable as ``policy_kwargs.features_extractor_class`` in ``ppo.yml``.
FEATURE_EXTRACTORS = {"mu_omega": MuOmegaFeatures, "measured_scaled": MeasuredScaledFeatures,
                      "identified": IdentifiedFeatures, "privileged": PrivilegedFeatures}

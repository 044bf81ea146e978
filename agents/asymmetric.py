r"""Asymmetric actor-critic for SB3's PPO: the critic sees privileged state, the actor does not.

Pinto, Andrychowicz, Welinder, Zaremba, Abbeel 2018, "Asymmetric actor critic for image-based robot
learning": a critic used only in training may see state the deployed actor cannot. Here that state
is the disturbance's phase (the env's ``critic_phase``): at small :math:`\mu\Omega` the phase at
which an interval starts sets most of its reward's spread between episodes, far more than a change
of :math:`c_1` near its optimum does (``python -m studies.learned_schedules.reward_noise`` prints
both; studies/learned_schedules/README.md), and a critic blind to it leaves that spread in the
actor's advantages.

:class:`AsymmetricActorCriticPolicy` is SB3's ``ActorCriticPolicy`` with separate feature
extractors of :class:`agents.features.PrivilegedFeatures`: the actor's zeroes the privileged entries
(so its actions do not depend on them), the critic's passes them. The saved model predicts from
the same observation the env gives; nothing else changes. Named ``AsymmetricMlpPolicy`` in ppo.yml.
"""

from __future__ import annotations

from stable_baselines3.common.policies import ActorCriticPolicy

from .config import POLICY_NAMES
from .features import PrivilegedFeatures

__all__ = ["AsymmetricActorCriticPolicy", "POLICIES"]


class AsymmetricActorCriticPolicy(ActorCriticPolicy):
    """``ActorCriticPolicy`` whose critic alone sees the observation's privileged entries.

    Needs ``features_extractor_class=PrivilegedFeatures``; ``share_features_extractor`` is False
    (a shared extractor would hand the actor what the critic sees)."""

    def __init__(self, *args, share_features_extractor: bool = False, **kwargs):
        if share_features_extractor:
            raise ValueError("share_features_extractor must be False for AsymmetricMlpPolicy (the actor must not "
                             "see the critic's privileged entries)")
        if kwargs.get("features_extractor_class") is not PrivilegedFeatures:
            raise ValueError("AsymmetricMlpPolicy needs policy_kwargs.features_extractor_class: privileged, got "
                             f"{kwargs.get('features_extractor_class')!r}")
        super().__init__(*args, share_features_extractor=False, **kwargs)

    def _build(self, lr_schedule) -> None:
        # ActorCriticPolicy.__init__ has made both extractors (blind) before it builds the networks
        self.vf_features_extractor.sees_privileged.fill_(1.0)
        super()._build(lr_schedule)


#: Policy names usable as ``policy`` in ``ppo.yml`` (YAML holds names), besides SB3's own "MlpPolicy".
POLICIES = {"MlpPolicy": "MlpPolicy", "AsymmetricMlpPolicy": AsymmetricActorCriticPolicy}
assert tuple(POLICIES) == POLICY_NAMES  # validate_config checks names without importing SB3


def policy_from_config(name) -> str | type:
    """The ``policy`` argument of SB3's PPO for a ppo.yml ``policy`` name (:data:`POLICIES`)."""
    if not isinstance(name, str) or name not in POLICIES:
        raise ValueError(f"policy must be one of {sorted(POLICIES)}, got {name!r}")
    return POLICIES[name]

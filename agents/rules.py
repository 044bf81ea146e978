r"""The learned schedule against the two reference rules and every model-based design.

The reference designs are paper 000's :math:`\mu^*` rule (``mu_star_rule``) and the complete
model-based design for the env's own reward (``hb_reward_rule``, :mod:`baselines.model_based`).
"At least as good" means learned :math:`\ge` reference :math:`-` :data:`TOLERANCE` reward per step
(0.01, about 1 % in :math:`A\cdot P` since the reward is :math:`-\ln A - \ln P` up to constants),
fixed before any result was looked at. Keys of :func:`rule_summary` (``None`` where a policy is missing):

=====================================  ===============================================================
``tolerance``                          :data:`TOLERANCE`
``fraction_at_least_<ref>``            fraction of conditions with learned >= ref - tol, for ``mu_star_rule``,
                                       ``hb_reward_rule``, ``oracle_table``, ``hb_identify`` (when present)
``fraction_at_least_model_based``      the same against the per-condition best of :data:`MODEL_BASED`
``oracle_share_over_<rule>``           sum(learned - rule) / sum(oracle - rule), both over the conditions
                                       where oracle - rule > tol (pooled; ``n_oracle_above_<rule>`` of them)
``mean_reward_model_based_best``       mean over conditions of the per-condition best model-based reward
=====================================  ===============================================================
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

__all__ = ["rule_summary", "RULE_KEYS", "TOLERANCE", "REFERENCE_RULES", "MODEL_BASED"]

TOLERANCE = 0.01
REFERENCE_RULES = ("mu_star_rule", "hb_reward_rule")
#: Every design computed from the model (HB) and the bounds alone, without simulation.
MODEL_BASED = ("sta_classical", "sta_hb_amplitude", "sta_hb_power", "fosmc", "mu_star_rule", "sta_hb_reward",
               "hb_reward_rule")
#: References of a ``fraction_at_least_<name>`` key.
AT_LEAST = REFERENCE_RULES + ("oracle_table", "hb_identify")
RULE_KEYS = (("tolerance", "fraction_at_least_model_based", "mean_reward_model_based_best")
             + tuple(f"fraction_at_least_{n}" for n in AT_LEAST)
             + tuple(f"oracle_share_over_{n}" for n in REFERENCE_RULES)
             + tuple(f"n_oracle_above_{n}" for n in REFERENCE_RULES))


def _share(learned: np.ndarray, rule: np.ndarray, oracle: np.ndarray, tol: float) -> tuple[float | None, int]:
    above = oracle - rule > tol
    if not above.any():
        return None, 0
    return float((learned[above] - rule[above]).sum() / (oracle[above] - rule[above]).sum()), int(above.sum())


def rule_summary(rewards: Mapping[str, np.ndarray], tol: float = TOLERANCE) -> dict:
    """The keys of the module docstring from per-condition rewards ``name -> array`` (same order)."""
    out: dict = {k: None for k in RULE_KEYS}
    out["tolerance"] = float(tol)
    if "learned" not in rewards:
        return out
    learned = np.asarray(rewards["learned"], float)
    for name in AT_LEAST:
        if name in rewards:
            out[f"fraction_at_least_{name}"] = float(np.mean(learned >= np.asarray(rewards[name], float) - tol))
    mb = [np.asarray(rewards[n], float) for n in MODEL_BASED if n in rewards]
    if mb:
        best = np.max(np.stack(mb), axis=0)
        out["fraction_at_least_model_based"] = float(np.mean(learned >= best - tol))
        out["mean_reward_model_based_best"] = float(best.mean())
    if "oracle" in rewards:
        oracle = np.asarray(rewards["oracle"], float)
        for name in REFERENCE_RULES:
            if name in rewards:
                share, n = _share(learned, np.asarray(rewards[name], float), oracle, tol)
                out[f"oracle_share_over_{name}"], out[f"n_oracle_above_{name}"] = share, n
    return out

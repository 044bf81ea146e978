"""Reference policies for ``Chattering-v0`` (paper 000's designs and a simulation oracle) and the
evaluation that scores any policy on pinned conditions (``chatter-gym evaluate``;
docs/baselines.md)."""

from .evaluate import RECORD_KEYS, default_conditions, evaluate_policies, quick_conditions
from .oracle import OracleBudget, OraclePolicy, search_oracle
from .policies import (CONSTANT_BASELINES, ConstantActionPolicy, FosmcPolicy, GainRulePolicy, MuStarRulePolicy,
                       Predictor, StaPolicy, constant_baselines)
from .registry import BASELINE_NAMES, make_baselines
from .report import write_report
from .saved import SavedModelPolicy
from .hb_reward import hb_predicted_reward, sta_hb_reward_c1
from .model_based import HbRewardRulePolicy
from .identify import HbIdentifyPolicy
from .table import OracleTablePolicy

__all__ = ["HbIdentifyPolicy", "HbRewardRulePolicy", "OracleTablePolicy", "hb_predicted_reward", "sta_hb_reward_c1",
           "BASELINE_NAMES", "CONSTANT_BASELINES", "ConstantActionPolicy", "FosmcPolicy", "GainRulePolicy",
           "MuStarRulePolicy", "OracleBudget", "OraclePolicy", "Predictor", "RECORD_KEYS", "SavedModelPolicy",
           "StaPolicy", "constant_baselines", "default_conditions", "evaluate_policies", "make_baselines",
           "quick_conditions", "search_oracle", "write_report"]

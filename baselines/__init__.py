"""Reference policies for ``Chattering-v0`` (paper 000's designs and a simulation oracle) and the
evaluation that scores any policy on pinned conditions (``chatter-gym evaluate``;
docs/baselines.md)."""

from .evaluate import RECORD_KEYS, default_conditions, evaluate_policies, quick_conditions
from .identify import HbIdentifyPolicy
from .model_based import HbRewardRulePolicy
from .oracle import OracleBudget, OraclePolicy, search_oracle
from .policies import ConstantActionPolicy, FosmcPolicy, MuStarRulePolicy, StaPolicy
from .registry import BASELINE_NAMES, make_baselines
from .report import write_report
from .saved import SavedModelPolicy
from .table import OracleTablePolicy

__all__ = ["make_baselines", "BASELINE_NAMES", "evaluate_policies", "default_conditions", "quick_conditions",
           "RECORD_KEYS", "write_report", "StaPolicy", "FosmcPolicy", "MuStarRulePolicy", "HbRewardRulePolicy",
           "HbIdentifyPolicy", "ConstantActionPolicy", "OraclePolicy", "OracleBudget", "search_oracle",
           "OracleTablePolicy", "SavedModelPolicy"]

"""Reference policies for ``Chattering-v0`` (paper 000's designs and a simulation oracle) and the
evaluation that scores any policy on pinned conditions (``chatter-gym evaluate``; docs/baselines.md).

Names are imported lazily (PEP 562), so ``python -m baselines.evaluate`` runs its module once.
"""

from importlib import import_module

_EXPORTS = {
    "BASELINE_NAMES": "policies", "ConstantActionPolicy": "policies", "FosmcPolicy": "policies",
    "GainRulePolicy": "policies", "MuStarRulePolicy": "policies", "Predictor": "policies", "StaPolicy": "policies",
    "make_baselines": "policies", "OracleBudget": "oracle", "OraclePolicy": "oracle", "search_oracle": "oracle",
    "RECORD_KEYS": "evaluate", "default_conditions": "evaluate", "evaluate_policies": "evaluate",
    "quick_conditions": "evaluate", "write_report": "report", "SavedModelPolicy": "saved",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name not in _EXPORTS:
        raise AttributeError(f"module 'baselines' has no attribute {name!r}")
    value = getattr(import_module(f".{_EXPORTS[name]}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(list(globals()) + __all__)

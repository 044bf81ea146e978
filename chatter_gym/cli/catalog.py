"""The library's values that the parsers show (choices, defaults, lists in help texts), copied here.

Building a parser must not import the library's heavy modules: ``chatter_gym.sim``, ``.hb``,
``.orbits``, ``.reproduce`` and :mod:`baselines` load numba and scipy when imported (about 0.6 s of
CPU before ``--help`` could print). Each name below is a copy of the library value named beside it,
and ``tests/architecture/test_import_cost.py`` checks every copy against its source (:data:`SOURCES`),
so a change in the library fails that test instead of drifting here.
"""

from __future__ import annotations

__all__ = ["DEFAULT_X0", "HB_CONSTANTS", "DESIGN_OBJECTIVES", "CONTINUATION_PARAMETERS", "BASELINE_NAMES",
           "PAPERS", "PAPER_TABLES", "SOURCES"]

#: ``chatter_gym.sim.steady.DEFAULT_X0``: the simulation's initial sigma.
DEFAULT_X0 = 1.0
#: ``chatter_gym.hb.describing_functions.CONSTANTS``: the Gamma-function constants.
HB_CONSTANTS = ("exact", "paper")
#: ``chatter_gym.hb.design.OBJECTIVES``: what the STA design minimises.
DESIGN_OBJECTIVES = ("amplitude", "power")
#: ``chatter_gym.orbits._continuation.PARAMETER_HELP``: the parameters a branch is continued in.
CONTINUATION_PARAMETERS = ("mu (paper-000 loop), a controller field (M, hysteresis, boundary_layer, k1, k2, rho, "
                           "beta), or a coefficient plant_num[i], plant_den[i], actuator_num[i], actuator_den[i] "
                           "(index i from the highest power)")
#: ``baselines.registry.BASELINE_NAMES``: the baselines ``evaluate`` scores.
BASELINE_NAMES = ("sta_classical", "sta_hb_amplitude", "sta_hb_power", "fosmc", "sta_hb_reward", "mu_star_rule",
                  "hb_reward_rule", "oracle")
#: ``chatter_gym.reproduce.PAPERS``: paper key -> full name.
PAPERS = {"000": "perez-ventura-fridman-fosmc-vs-sta", "002": "boiko-fridman-2005-continuous-smc"}
#: The tables of ``chatter_gym.reproduce.registry(key)`` for each paper key, in the registry's order.
PAPER_TABLES = {"000": ("I", "II", "III", "IV", "V", "text"), "002": ("Example 1", "I")}

#: Name here -> (module, attribute) of the library value it copies (PAPER_TABLES: computed from the
#: registry by the test).
SOURCES = {"DEFAULT_X0": ("chatter_gym.sim.steady", "DEFAULT_X0"),
           "HB_CONSTANTS": ("chatter_gym.hb.describing_functions", "CONSTANTS"),
           "DESIGN_OBJECTIVES": ("chatter_gym.hb.design", "OBJECTIVES"),
           "CONTINUATION_PARAMETERS": ("chatter_gym.orbits._continuation", "PARAMETER_HELP"),
           "BASELINE_NAMES": ("baselines.registry", "BASELINE_NAMES"),
           "PAPERS": ("chatter_gym.reproduce", "PAPERS")}

"""Harmonic balance for sliding-mode chattering: describing functions, the general HB solver with
stability, closed forms for paper 000's loop, STA gain design and the exact relay orbit."""

from .closed_form import ClosedForm, fosmc_closed_form, sta_closed_form
from .describing_functions import (CONSTANTS, PAPER_CONSTANTS, DescribingFunction, IdealRelay, PowerFractionalDF,
                                   RelayWithHysteresis, Saturation, SuperTwistingDF, describing_function, power_constant)
from .design import (OBJECTIVES, StaDesign, critical_mu, design_sta, design_sta_predictions, finite_time_conditions,
                     fosmc_prediction, k1_min_amplitude, k1_min_power)
from .relay_orbit import relay_orbits
from .reward import hb_predicted_reward, hb_predicted_rewards, hb_reward_rule_picks_sta, sta_hb_reward_c1
from .results import HarmonicBalanceResult, PeriodicSolution
from .solver import BALANCE_TOL, as_transfer_function, harmonic_balance, stability_index

__all__ = ["ClosedForm", "fosmc_closed_form", "sta_closed_form", "CONSTANTS", "PAPER_CONSTANTS",
           "DescribingFunction", "IdealRelay", "RelayWithHysteresis", "Saturation", "PowerFractionalDF",
           "SuperTwistingDF", "describing_function", "power_constant", "OBJECTIVES", "StaDesign", "critical_mu",
           "design_sta", "design_sta_predictions", "finite_time_conditions", "fosmc_prediction", "k1_min_amplitude",
           "k1_min_power",
           "relay_orbits", "HarmonicBalanceResult", "PeriodicSolution", "BALANCE_TOL", "as_transfer_function",
           "harmonic_balance", "stability_index", "hb_predicted_reward", "hb_predicted_rewards",
           "hb_reward_rule_picks_sta", "sta_hb_reward_c1"]

r"""Paper 000's design coefficients, one copy for the whole project (``perez-ventura-fridman``).

Classical designs: FOSMC :math:`M = 1.1\,\delta` (eq. 3) and Levant's super-twisting
:math:`k_1 = 1.5\sqrt\Delta,\ k_2 = 1.1\,\Delta` (eq. 4). HB-optimal super-twisting, rounded as the
paper prints them: :math:`k_1 = 2.127\sqrt\Delta` (amplitude, Remark 2) and
:math:`1.504\sqrt\Delta` (power, Remark 3), with :math:`k_2 = 1.1\,\Delta`. They define the
baselines and the env's warm-up gains; :func:`chatter_gym.hb.design_sta` computes the unrounded
optima (tests/baselines/test_baselines_rules.py checks the rounding).
"""

__all__ = ["M_FACTOR", "LEVANT_C1", "K2_FACTOR", "HB_AMPLITUDE_C1", "HB_POWER_C1", "HB_C1"]

#: M / delta of the classical FOSMC (eq. 3)
M_FACTOR = 1.1
#: k1 / sqrt(Delta) of Levant's STA (eq. 4)
LEVANT_C1 = 1.5
#: k2 / Delta of every STA design of the paper (eq. 4, Remarks 2-3)
K2_FACTOR = 1.1
#: k1 / sqrt(Delta) minimising the HB amplitude (Remark 2) and the HB power (Remark 3), rounded
HB_AMPLITUDE_C1 = 2.127
HB_POWER_C1 = 1.504
HB_C1 = {"amplitude": HB_AMPLITUDE_C1, "power": HB_POWER_C1}

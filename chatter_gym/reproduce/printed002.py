"""Paper 002 (Boiko & Fridman 2005) as printed: the loop and gains of Example 1 and Table I.

Plain data, the one copy shared by :mod:`chatter_gym.reproduce` and the tests. A number is printed
as that float (its digits set the precision), a word or a "0" the paper prints as text stays text.
"""

__all__ = ["PLANT", "ACT", "STA_GAINS", "RELAY_M", "PFSM_GAINS", "EXAMPLE_1", "TABLE_I"]

#: plant (s+1)/(s^2+s+1) and the two actuators, coefficients highest power first
PLANT = ((1.0, 1.0), (1.0, 1.0, 1.0))
ACT = {"1/(0.01s+1)": ((1.0,), (0.01, 1.0)), "1/(0.0001s^2+0.01s+1)": ((1.0,), (1e-4, 0.01, 1.0))}
#: STA lambda = k1 = 0.6, gamma = k2 = 0.8 (Example 1); relay c = 1; PFSM beta = 1, q/p = 1/3
STA_GAINS, RELAY_M, PFSM_GAINS = (0.6, 0.8), 1.0, (1.0, 1.0 / 3.0)
#: Example 1 (STA, first actuator): DF frequency, amplitude a_y and eq. (15)'s stability index
EXAMPLE_1 = {"frequency": 66.16, "amplitude": 2.33e-4, "stability_index": -3.267e4}
#: Table I, columns STA, FOSMC, PFSM each with actuator 1 then 2
TABLE_I = {"Omega (DF analysis)": (66.16, 55.18, "infinite", 100.00, "infinite", 100.00),
           "Omega (simulations)": (64.96, 54.14, "converging to infinity", 99.26, "converging to infinity", 99.67),
           "amplitude": (2.33e-4, 4.81e-4, "0", 1.27e-4, "0", 1.24e-6)}

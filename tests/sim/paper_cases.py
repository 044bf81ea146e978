"""The simulated cases of paper 000 (perez-ventura-fridman), shared by the simulator tests.

Rows and columns come from the one printed copy, :mod:`chatter_gym.reproduce.printed000`."""

import math

from chatter_gym.params import Disturbance, FirstOrderSMC, Loop, SuperTwisting
from chatter_gym.reproduce.printed000 import MUS_I, OMEGAS, TABLE_II, TABLE_III, TABLE_V_MU


def table_cases():
    """(label, loop, controller, disturbance) for every simulated cell of Tables I, II, III, V."""
    cases = []
    for mu in MUS_I:
        for Om in OMEGAS:
            d = Disturbance(1.0, Om)
            cases.append((f"I fosmc mu={mu} Omega={Om}", Loop.second_order_actuator(mu), FirstOrderSMC(1.1), d))
            cases.append((f"I sta mu={mu} Omega={Om}", Loop.second_order_actuator(mu),
                          SuperTwisting(1.5 * math.sqrt(Om), 1.1 * Om), d))
    for c in (*TABLE_II, *TABLE_III):  # Tables II and III: Delta = 10, mu = 0.01
        cases.append((f"II/III k1={c}sqrt(10)", Loop.second_order_actuator(0.01),
                      SuperTwisting(c * math.sqrt(10.0), 11.0), Disturbance()))
    for mu in TABLE_V_MU:  # Table V: delta = Delta = 60
        cases.append((f"V fosmc mu={mu}", Loop.second_order_actuator(mu), FirstOrderSMC(66.0), Disturbance()))
        cases.append((f"V sta mu={mu}", Loop.second_order_actuator(mu),
                      SuperTwisting(2.127 * math.sqrt(60.0), 66.0), Disturbance()))
    return cases

"""The simulated cases of paper 000 (perez-ventura-fridman), shared by the simulator tests."""

import math

from chatter_gym.params import Disturbance, FirstOrderSMC, Loop, SuperTwisting


def table_cases():
    """(label, loop, controller, disturbance) for every simulated cell of Tables I, II, III, V."""
    cases = []
    for mu in (0.1, 0.01, 0.001):
        for Om in (1.0, 10.0, 100.0):
            d = Disturbance(1.0, Om)
            cases.append((f"I fosmc mu={mu} Omega={Om}", Loop.second_order_actuator(mu), FirstOrderSMC(1.1), d))
            cases.append((f"I sta mu={mu} Omega={Om}", Loop.second_order_actuator(mu),
                          SuperTwisting(1.5 * math.sqrt(Om), 1.1 * Om), d))
    for c in (1.5, 2.127, 2.5, 1.0, 1.504, 2.0):  # Tables II and III: Delta = 10, mu = 0.01
        cases.append((f"II/III k1={c}sqrt(10)", Loop.second_order_actuator(0.01),
                      SuperTwisting(c * math.sqrt(10.0), 11.0), Disturbance()))
    for mu in (0.2, 0.1768, 0.125, 0.1):  # Table V: delta = Delta = 60
        cases.append((f"V fosmc mu={mu}", Loop.second_order_actuator(mu), FirstOrderSMC(66.0), Disturbance()))
        cases.append((f"V sta mu={mu}", Loop.second_order_actuator(mu),
                      SuperTwisting(2.127 * math.sqrt(60.0), 66.0), Disturbance()))
    return cases

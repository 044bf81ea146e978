# Where can harmonic balance be trusted?  HB's relative error (HB / simulation - 1) in amplitude,
# frequency and power of the chattering.  Regenerate (about 2 min on 2 cores):
#   chatter-gym sweep docs/sweeps/hb_trust.yml --out docs/sweeps/hb_trust --n-jobs 2
name: hb-trust
description: HB (describing function) against simulation, paper 000's loop and paper 002's plant
compute: [simulate, hb]
studies:
  # Paper 000: 1/(s (mu s + 1)^2), STA k1 = c1 sqrt(Delta), k2 = 1.1 Delta, Delta = alpha Omega,
  # alpha = 1 (the disturbance at its bound |dF/dt| <= Delta). By the loop's scaling the errors
  # depend only on mu*Omega and c1; undisturbed, only on c1.
  - name: paper000
    fixed: {plant: integrator, actuator_order: 2, mu: 0.01, alpha: 1.0, controller: sta, c2: 1.1, windows: 10}
    grid:
      disturbed: [false, true]
      c1: {linspace: [1.0, 3.0, 9]}
      mu_Omega: {logspace: [-3, 1, 17]}
  # Paper 002's plant (s+1)/(s^2+s+1) with actuators 1/(mu s + 1)^n, n = 1, 2, 3, and the
  # controllers of its Example 1 / Table I: STA k1 = 0.6, k2 = 0.8; relay c = 1; PFSM beta = 1, rho = 1/3.
  - name: paper002
    fixed: {plant_num: [1.0, 1.0], plant_den: [1.0, 1.0, 1.0], disturbed: false}
    grid:
      controller:
        - {controller: sta, k1: 0.6, k2: 0.8}
        - {controller: fosmc, M: 1.0}
      actuator_order: [1, 2, 3]
      mu: [0.001, 0.003, 0.01, 0.03, 0.1]
  # PFSM: orders 2 and 3 only (with a first-order actuator HB predicts no oscillation and the
  # simulation slides ideally, dt-limited: a long run that measures the step size, not chattering).
  - name: paper002-pfsm
    fixed: {plant_num: [1.0, 1.0], plant_den: [1.0, 1.0, 1.0], disturbed: false, controller: pfsm, beta: 1.0,
            rho: 0.3333333333333333}
    grid:
      actuator_order: [2, 3]
      mu: [0.001, 0.003, 0.01, 0.03, 0.1]
heatmaps:
  - {study: paper000, columns: [err_amplitude, err_frequency, err_power], x: mu_Omega, y: c1, facet: disturbed,
     file: hb_trust_000.png, title: "paper 000 loop, STA k2 = 1.1 Delta: HB / simulation - 1"}
  - {study: [paper002, paper002-pfsm], columns: [err_amplitude, err_frequency, err_power], x: actuator_order, y: mu, facet: controller,
     file: hb_trust_002.png, title: "paper 002 plant, actuator 1/(mu s + 1)^n: HB / simulation - 1 (grey: HB predicts no oscillation)"}

# The paper's Simulation 1 (Figure 2): the sliding dynamics (27), i.e. system (6) with
# l1 = alpha1, l2 = beta1, from x1(0) = 1, for the four parameter cases of Section IV.
# Writes results/sim1_sensitivity/fig2_convergence.png and sim1_table.csv.
#
# Settling time = first entry of |x1| into 1e-6 (interpolated), compared with the exact time
# T(1) - T(1e-6) to reach that band. From x1(0) = 1 the state never leaves |x1| <= 1, where the
# exponents are k1 = 1, k2 = m2: m1 plays no role, so cases 1 and 3 are the same trajectory.
name: sim1_sensitivity
description: >
  Simulation 1: sliding dynamics x1' = -alpha1 sig^k1(x1) - beta1 sig^k2(x1) (eq. 27) from
  x1(0) = 1, open loop, four cases of (alpha1 = beta1, m1, m2).
paper: simulation1
plant:
  type: sliding_dynamics
  l1: 1              # alpha1
  l2: 1              # beta1
  m1: 9/5
  m2: 5/9
  exponent_at_one: inner   # |x1| = 1 at t = 0; |x1|^k = 1 for every k, so either gives the same rate
reference: "0"
disturbance: "0"
initial_state: {x1: 1.0, x2: 0.0}   # x2 is not a state of this first-order plant (recorded as x1')
controllers:
  - type: open_loop
    label: open_loop
    source: paper
    note: "Simulation 1 concerns the sliding dynamics only: no control"
cases:
  - {label: case1, note: "alpha1 = beta1 = 1, m1 = 9/5, m2 = 5/9", plant: {l1: 1, l2: 1, m1: 9/5, m2: 5/9}}
  - {label: case2, note: "alpha1 = beta1 = 2.5", plant: {l1: 2.5, l2: 2.5, m1: 9/5, m2: 5/9}}
  - {label: case3, note: "m1 = 11/5", plant: {l1: 1, l2: 1, m1: 11/5, m2: 5/9}}
  - {label: case4, note: "m2 = 7/9", plant: {l1: 1, l2: 1, m1: 9/5, m2: 7/9}}
simulation:
  integrator: rk4
  dt: 0.001
  t_final: 4
  control_update: sampled
metrics:
  threshold: 1.0e-6
  mode: first_entry
output:
  directory: results
  figures: {}
  timeseries: true

name: bad
plant: {type: two_link_arm}
reference: ["sin(t)", "cos(t)"]
initial_state: {x1: [1.0, -0.5], x2: [0.0, 0.0]}
controllers:
  - type: proposed
    label: proposed
    alpha1: [1, -1]
simulation: {dt: 0.001, t_final: 1}
# expect: error: tests/bad_configs/joints_gain_out_of_range.yaml:8:17 controllers[0].alpha1[1] = -1: must satisfy 0 < alpha1 (Theorem 2) (joint q2)

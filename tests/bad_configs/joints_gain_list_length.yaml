name: bad
plant: {type: two_link_arm}
reference: ["sin(t)", "cos(t)"]
initial_state: {x1: [1.0, -0.5], x2: [0.0, 0.0]}
controllers:
  - type: proposed
    label: proposed
    alpha1: [1, 2, 3]
simulation: {dt: 0.001, t_final: 1}
# expect: error: tests/bad_configs/joints_gain_list_length.yaml:8:13 controllers[0].alpha1: a list of 3 for the 2 joints q1, q2: give one number, or one per joint

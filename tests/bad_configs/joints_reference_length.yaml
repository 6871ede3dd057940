name: bad
plant: {type: two_link_arm}
reference: ["sin(t)", "cos(t)", "0"]
initial_state: {x1: [1.0, -0.5], x2: [0.0, 0.0]}
controllers:
  - type: proposed
    label: proposed
simulation: {dt: 0.001, t_final: 1}
# expect: error: tests/bad_configs/joints_reference_length.yaml:3:12 reference: 3 expressions for the 2 joints q1, q2 of two_link_arm: give one per joint

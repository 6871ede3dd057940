name: bad
plant: {type: two_link_arm}
reference: ["sin(t)", "cos(t)"]
initial_state: {x1: [1.0, -0.5], x2: [0.0, 0.0]}
controllers:
  - type: proposed
    label: proposed
simulation: {dt: 0.001, t_final: 1}
model: {type: two_link_arm, m1: -1}
# expect: error: tests/bad_configs/joints_model_field.yaml:9:33 model.m1 = -1: must satisfy 0 < m1 (physics)

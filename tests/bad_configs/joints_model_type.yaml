name: bad
plant: {type: two_link_arm}
reference: ["sin(t)", "cos(t)"]
initial_state: {x1: [1.0, -0.5], x2: [0.0, 0.0]}
controllers:
  - type: proposed
    label: proposed
simulation: {dt: 0.001, t_final: 1}
model: {type: inverted_pendulum, m: 0.1}
# expect: error: tests/bad_configs/joints_model_type.yaml:9:15 model.type = 'inverted_pendulum': must be the plant's type 'two_link_arm': the controller's model is a plant of the same type with other parameters

name: bad
plant: {type: two_link_arm}
model: {type: two_link_arm, m1: 1.2}
reference: ["sin(t)", "cos(t)"]
initial_state: {x1: [1.0, -0.5], x2: [0.0, 0.0]}
controllers:
  - {type: proposed, label: p}
simulation: {dt: 0.001, t_final: 1}
evidence: {n: 10}
# expect: error: tests/bad_configs/joints_model_evidence.yaml:3:8 model: does not combine with evidence: on n joints the fixed-time evidence runs the exact model

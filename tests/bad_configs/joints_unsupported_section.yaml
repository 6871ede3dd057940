name: bad
plant: {type: two_link_arm}
reference: ["sin(t)", "cos(t)"]
initial_state: {x1: [1.0, -0.5], x2: [0.0, 0.0]}
controllers:
  - type: proposed
    label: proposed
simulation: {dt: 0.001, t_final: 1}
paper: simulation1
# expect: error: tests/bad_configs/joints_unsupported_section.yaml:9:8 paper = 'simulation1': not supported for plants of n > 1 joints yet (two_link_arm has 2: q1, q2); the paper's Simulations 1 and 2 are one-joint experiments

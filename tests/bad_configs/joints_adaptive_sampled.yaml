name: bad
plant: {type: two_link_arm}
reference: ["sin(t)", "cos(t)"]
initial_state: {x1: [1.0, -0.5], x2: [0.0, 0.0]}
controllers:
  - {type: proposed, label: p}
simulation: {integrator: adaptive, dt: 0.001, t_final: 1, control_update: sampled}
# expect: error: tests/bad_configs/joints_adaptive_sampled.yaml:7:75 simulation.control_update = 'sampled': must be continuous with integrator adaptive on n joints (the law is evaluated at every stage)

name: bad
plant: {type: two_link_arm}
model: {type: two_link_arm, m1: 1.2}
reference: ["sin(t)", "cos(t)"]
initial_state: {x1: [1.0, -0.5], x2: [0.0, 0.0]}
controllers:
  - {type: proposed, label: p}
simulation: {integrator: adaptive, dt: 0.001, t_final: 1, control_update: continuous}
# expect: error: tests/bad_configs/joints_adaptive_model.yaml:3:8 model: runs on simulation.integrator rk4 or euler on n joints (the numpy n-joint loop), not adaptive

# The proposed controller regulating a double integrator x1' = x2, x2' = u + d.
name: double_integrator
plant:
  type: double_integrator
reference: "0"
disturbance: "0.5*sin(2*t)"
initial_state: {x1: 2.0, x2: -1.0}
controllers:
  - type: proposed
    label: proposed
    derivative_term: exact
simulation:
  dt: 0.001
  t_final: 6
metrics:
  threshold: 0.001

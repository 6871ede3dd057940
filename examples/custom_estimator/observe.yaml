# The proposed controller on the double integrator, x2 given by the example plugin `eso` from
# a noisy x1. Needs the plugin installed: pip install -e examples/custom_estimator
name: eso_observe
plant: {type: double_integrator}
reference: "0"
disturbance: "0.5*sin(2*t)"
initial_state: {x1: 2.0, x2: -1.0}
controllers:
  - type: proposed
    label: proposed
    derivative_term: exact
simulation: {dt: 0.001, t_final: 6}
sensor:
  measured: [x1]
  std: {x1: 1.0e-5}
  seed: 1
  estimator: {type: eso, omega: 60}
metrics: {threshold: 0.01}
output:
  figures: {tracking_error: tracking_error.png}

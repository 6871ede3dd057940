name: bad
plant: {type: inverted_pendulum}
reference: "sin(0.5*pi*t)"
disturbance: "sin(10*x1) + cos(x2)"
initial_state: {x1: 1.0, x2: 0.5}
controllers:
  - type: proposed
    label: proposed
simulation: {dt: 0.001, t_final: 1}
metrics: {sample_step: 0.0015}
# expect: error: tests/bad_configs/sample_step_not_multiple.yaml:10:24 metrics.sample_step = 0.0015: must be a whole multiple of simulation.dt = 0.001

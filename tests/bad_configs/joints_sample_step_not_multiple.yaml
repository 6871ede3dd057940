name: bad
plant: {type: two_link_arm}
reference: ["sin(t)", "cos(t)"]
initial_state: {x1: [1.0, -0.5], x2: [0.0, 0.0]}
controllers:
  - type: proposed
    label: proposed
simulation: {dt: 0.001, t_final: 1}
metrics: {sample_step: 0.0015, window: [0, 2]}
# expect: error: tests/bad_configs/joints_sample_step_not_multiple.yaml:9:24 metrics.sample_step = 0.0015: must be a whole multiple of simulation.dt = 0.001

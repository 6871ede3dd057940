name: bad
plant: {type: double_integrator}
initial_state: {x1: 1.0, x2: 0.0}
controllers:
  - type: proposed
    label: proposed
simulation: {dt: 0.001, t_final: 1, record_every: 10}
metrics: {sample_step: 0.001}
# expect: error: tests/bad_configs/sample_step_finer_than_record.yaml:8:24 metrics.sample_step = 0.001: must be a whole multiple of the recorded spacing simulation.dt * simulation.record_every = 0.01

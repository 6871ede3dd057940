name: bad
plant: {type: double_integrator}
initial_state: {x1: 1.0, x2: 0.0}
controllers:
  - type: open_loop
    label: free
simulation: {dt: 0.000001, t_final: 20.000001}
# expect: error: tests/bad_configs/one_step_over_the_limit.yaml:7:13 simulation: t_final / dt = 20000001: at most 20000000 steps are allowed

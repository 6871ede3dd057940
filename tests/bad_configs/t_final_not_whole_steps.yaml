name: bad
plant: {type: double_integrator}
initial_state: {x1: 1.0, x2: 0.0}
controllers:
  - type: proposed
    label: proposed
simulation: {dt: 0.001, t_final: 1.0015}
# expect: error: tests/bad_configs/t_final_not_whole_steps.yaml:7:13 simulation: t_final / dt = 1001.5: t_final must be a whole number of steps dt (the run would end at 1.002 s)

name: bad
plant: {type: two_link_arm}
reference: ["sin(t)", "cos(t)"]
initial_state: {x1: [1.0, -0.5], x2: [0.0, 0.0]}
controllers:
  - type: proposed
    label: proposed
simulation: {dt: 0.001, t_final: 1}
control: {period: 0.0025}
# expect: error: tests/bad_configs/joints_control_period.yaml:9:19 control.period = 0.0025: must be a whole multiple of simulation.dt = 0.001 s (got 0.0025 = 2.5 dt)

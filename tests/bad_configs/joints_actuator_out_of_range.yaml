name: bad
plant: {type: two_link_arm}
reference: ["sin(t)", "cos(t)"]
initial_state: {x1: [1.0, -0.5], x2: [0.0, 0.0]}
controllers:
  - type: proposed
    label: proposed
simulation: {dt: 0.001, t_final: 1}
actuator: {limit: 10, rate_limit: [100, -1]}
# expect: error: tests/bad_configs/joints_actuator_out_of_range.yaml:9:41 actuator.rate_limit[1] = -1: must satisfy 0 < rate_limit (actuator) (joint q2)

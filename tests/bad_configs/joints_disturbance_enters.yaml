name: bad
plant: {type: two_link_arm}
reference: ["sin(t)", "cos(t)"]
disturbance: ["0.5*sin(2*t)", "0"]
disturbance_enters: torque
initial_state: {x1: [1.0, -0.5], x2: [0.0, 0.0]}
controllers:
  - type: proposed
    label: proposed
simulation: {dt: 0.001, t_final: 1}
# expect: error: tests/bad_configs/joints_disturbance_enters.yaml:5:21 disturbance_enters = 'torque': Input should be 'acceleration' or 'input'

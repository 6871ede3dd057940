name: bad
plant: {type: two_link_arm}
reference: ["sin(t)", "cos(t)"]
disturbance: ["0.1*sin(x1)", "0"]
initial_state: {x1: [1.0, -0.5], x2: [0.0, 0.0]}
controllers:
  - type: proposed
    label: proposed
simulation: {dt: 0.001, t_final: 1}
# expect: error: tests/bad_configs/joints_disturbance_variable.yaml:4:15 disturbance[0] = '0.1*sin(x1)': expression '0.1*sin(x1)': name 'x1' is not allowed (allowed: dq1, dq2, e, pi, q1, q2, t) at column 9 ('x1') (joint q1)

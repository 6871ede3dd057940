name: bad
plant: {type: two_link_arm}
reference: ["sin(t)", "cos(t)"]
initial_state: {x1: [1.0, -0.5], x2: [0.0, 0.0]}
controllers:
  - type: proposed
    label: proposed
simulation: {dt: 0.001, t_final: 1}
sensor: {std: {x1: 1.0e-3}, bandwidth: {x1: 10}}
# expect: error: tests/bad_configs/joints_sensor_bandwidth.yaml:9:40 sensor.bandwidth: not supported for plants of n > 1 joints yet (white noise only)

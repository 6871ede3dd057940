name: bad
plant: {type: two_link_arm}
reference: ["sin(t)", "cos(t)"]
initial_state: {x1: [1.0, -0.5], x2: [0.0, 0.0]}
controllers:
  - type: proposed
    label: proposed
simulation: {dt: 0.001, t_final: 1}
sensor: {std: {x1: 1.0e-3}, bandwidth: {x1: [10, 600]}}
# expect: error: tests/bad_configs/joints_sensor_bandwidth.yaml:9:45 sensor.bandwidth.x1: must be below the Nyquist frequency of the control samples, 500 Hz (period 0.001 s), got 600

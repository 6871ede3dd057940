name: bad
plant: {type: two_link_arm}
reference: ["sin(t)", "cos(t)"]
initial_state: {x1: [1.0, -0.5], x2: [0.0, 0.0]}
controllers:
  - type: proposed
    label: proposed
simulation: {dt: 0.001, t_final: 1}
sensor: {std: {x1: [1.0e-3, 1.0e-3, 2.0e-3], x2: 0.01}}
# expect: error: tests/bad_configs/joints_sensor_list_length.yaml:9:20 sensor.std.x1: 3 values for the 2 joints q1, q2 of two_link_arm: give one per joint

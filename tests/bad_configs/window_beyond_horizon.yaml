name: bad
plant: {type: inverted_pendulum}
reference: "sin(0.5*pi*t)"
disturbance: "sin(10*x1) + cos(x2)"
initial_state: {x1: 1.0, x2: 0.5}
controllers:
  - type: proposed
    label: proposed
simulation: {dt: 0.001, t_final: 1}
metrics: {window: [0, 5]}
# expect: error: tests/bad_configs/window_beyond_horizon.yaml:10:19 metrics.window: must end at or before simulation.t_final = 1

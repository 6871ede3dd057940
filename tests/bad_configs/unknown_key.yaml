name: bad
plant: {type: inverted_pendulum}
reference: "sin(0.5*pi*t)"
disturbance: "sin(10*x1) + cos(x2)"
initial_state: {x1: 1.0, x2: 0.5}
controllers:
  - type: proposed
    label: proposed
    alpah1: 2
simulation: {dt: 0.001, t_final: 1}
# expect: error: tests/bad_configs/unknown_key.yaml:9:5 controllers[0].alpah1: unknown field (not allowed here)

name: bad
plant: {type: inverted_pendulum}
reference: "sin(0.5*pi*t)"
disturbance: "sin(10*x1) + cos(x2)"
initial_state: {x1: 1.0, x2: 0.5}
controllers:
  - type: proposed
    label: proposed
simulation: {dt: 0.001, t_final: ten}
# expect: error: tests/bad_configs/string_for_number.yaml:9:34 simulation.t_final = 'ten': must be a number or a fraction such as '3/5', got 'ten'

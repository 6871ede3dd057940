name: bad
plant: {type: inverted_pendulum}
reference: "sin(0.5*pi*t)"
disturbance: "sin(10*x1) + cos(x2)"
initial_state: {x1: 1.0, x2: 0.5}
controllers:
  - type: proposed
    label: proposed
    m2: 0.4
simulation: {dt: 0.001, t_final: 1}
# expect: error: tests/bad_configs/m2_out_of_range.yaml:9:9 controllers[0].m2 = 0.4: must satisfy 1/2 < m2 < 1 (Theorem 2)

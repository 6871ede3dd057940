name: bad
plant: {type: inverted_pendulum}
reference: "sin(0.5*pi*t)"
disturbance: "sin(10*x1) + cos(x2)"
initial_state: {x1: 1.0, x2: 0.5}
controllers:
  - type: proposed
    label: proposed
    m1: 9/0
simulation: {dt: 0.001, t_final: 1}
# expect: error: tests/bad_configs/fraction_by_zero.yaml:9:9 controllers[0].m1 = '9/0': fraction '9/0' divides by zero

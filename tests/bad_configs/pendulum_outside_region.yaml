name: bad
plant: {type: inverted_pendulum}
reference: "sin(0.5*pi*t)"
disturbance: "sin(10*x1) + cos(x2)"
initial_state: {x1: 1.6, x2: 0.5}
controllers:
  - type: proposed
    label: proposed
simulation: {dt: 0.001, t_final: 1}
# expect: error: tests/bad_configs/pendulum_outside_region.yaml:5:21 initial_state.x1 = 1.6: initial state must lie in the valid region |x1| < pi/2

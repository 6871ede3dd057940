name: bad
plant: {type: inverted_pendulum}
reference: "sin(0.5*pi*t)"
disturbance: "sin(10*x1) + cos(x2)"
initial_state: {x1: 1.0, x2: 0.5}
controllers:
  - type: proposed
    label: proposed
    k: .nan
simulation: {dt: 0.001, t_final: 1}
# expect: error: tests/bad_configs/nan_gain.yaml:9:8 controllers[0].k = nan: must be a finite number

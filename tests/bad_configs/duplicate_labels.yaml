name: bad
plant: {type: inverted_pendulum}
reference: "sin(0.5*pi*t)"
disturbance: "sin(10*x1) + cos(x2)"
initial_state: {x1: 1.0, x2: 0.5}
controllers:
  - type: proposed
    label: proposed


  - type: polyakov
    label: proposed
simulation: {dt: 0.001, t_final: 1}
# expect: error: tests/bad_configs/duplicate_labels.yaml:12:12 controllers[1].label = 'proposed': controller labels must be unique; controllers[0] has it too

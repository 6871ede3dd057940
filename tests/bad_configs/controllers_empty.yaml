name: bad
plant: {type: inverted_pendulum}
reference: "sin(0.5*pi*t)"
disturbance: "sin(10*x1) + cos(x2)"
initial_state: {x1: 1.0, x2: 0.5}
controllers: []
simulation: {dt: 0.001, t_final: 1}
# expect: error: tests/bad_configs/controllers_empty.yaml:6:14 controllers: List should have at least 1 item after validation, not 0

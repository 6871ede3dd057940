name: bad
plant: {type: inverted_pendulum}
reference: "t.__class__"
disturbance: "sin(10*x1) + cos(x2)"
initial_state: {x1: 1.0, x2: 0.5}
controllers:
  - type: proposed
    label: proposed
simulation: {dt: 0.001, t_final: 1}
# expect: error: tests/bad_configs/expression_dunder.yaml:3:12 reference = 't.__class__': expression 't.__class__': Attribute is not allowed at column 1 ('t.__class__')

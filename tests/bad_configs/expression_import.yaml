name: bad
plant: {type: inverted_pendulum}
reference: "sin(0.5*pi*t)"
disturbance: "__import__('os').system('ls')"
initial_state: {x1: 1.0, x2: 0.5}
controllers:
  - type: proposed
    label: proposed
simulation: {dt: 0.001, t_final: 1}
# expect: error: tests/bad_configs/expression_import.yaml:4:14 disturbance = "__import__('os').system('ls')": expression "__import__('os').system('ls')": Attribute is not allowed (only named functions) at column 1 ("__import__('os').system")

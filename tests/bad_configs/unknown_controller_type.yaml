name: bad
plant: {type: inverted_pendulum}
reference: "sin(0.5*pi*t)"
disturbance: "sin(10*x1) + cos(x2)"
initial_state: {x1: 1.0, x2: 0.5}
controllers:
  - type: polyakow
    label: proposed
simulation: {dt: 0.001, t_final: 1}
# expect: error: tests/bad_configs/unknown_controller_type.yaml:7:11 controllers[0].type = 'polyakow': unknown type 'polyakow'; did you mean 'polyakov'? (known: li, open_loop, polyakov, proposed, super_twisting, super_twisting_discrete, zuo)

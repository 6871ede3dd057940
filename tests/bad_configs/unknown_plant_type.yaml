name: bad
plant: {type: inverted_pendulam}
reference: "sin(0.5*pi*t)"
disturbance: "sin(10*x1) + cos(x2)"
initial_state: {x1: 1.0, x2: 0.5}
controllers:
  - type: proposed
    label: proposed
simulation: {dt: 0.001, t_final: 1}
# expect: error: tests/bad_configs/unknown_plant_type.yaml:2:15 plant.type = 'inverted_pendulam': unknown type 'inverted_pendulam'; did you mean 'inverted_pendulum'? (known: double_integrator, inverted_pendulum, quadrotor_attitude, sliding_dynamics, two_link_arm)

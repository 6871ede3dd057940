name: bad
plant: {type: inverted_pendulum}
reference: "0.1*sin(t)"
disturbance: "0.5*sin(2*t)"
disturbance_enters: input
initial_state: {x1: 0.2, x2: 0.0}
controllers:
  - type: proposed
    label: proposed
simulation: {dt: 0.001, t_final: 1}
# expect: error: tests/bad_configs/disturbance_enters_one_joint.yaml:5:21 disturbance_enters = 'input': on a plant of one joint the disturbance is an acceleration (x2' = f + b u + d): 'acceleration' only ('input' is for plants of n > 1 joints); write an input disturbance as b times it

name: bad
plant: {type: inverted_pendulum}
reference: "sin(0.5*pi*t)"
disturbance: "sin(10*x1) + cos(x2)"
initial_state: {x1: 1.0, x2: 0.5}
controllers:
  - type: proposed
    label: proposed
simulation: {dt: 0.5, t_final: 1}
# expect: error: tests/bad_configs/too_few_steps.yaml:9:13 simulation: t_final / dt = 2: the horizon must hold at least 10 steps

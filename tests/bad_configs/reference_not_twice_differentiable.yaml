name: bad
plant: {type: inverted_pendulum}
reference: "abs(sin(t))"
disturbance: "sin(10*x1) + cos(x2)"
initial_state: {x1: 1.0, x2: 0.5}
controllers:
  - type: proposed
    label: proposed
simulation: {dt: 0.001, t_final: 1}
# expect: error: tests/bad_configs/reference_not_twice_differentiable.yaml:3:12 reference = 'abs(sin(t))': expression 'abs(sin(t))': its second derivative '-sin(t)*sign(sin(t)) + 2*cos(t)**2*DiracDelta(sin(t))' is not an ordinary function of t; the controllers need x1d, x1d' and x1d'' (eq. (16)), so use a twice-differentiable reference

# Simulation 2 of the paper with the proposed FFNTSM controller only.
name: sip_proposed
description: >
  Single inverted pendulum (eq. 30, Table 1) tracking x1d = sin(0.5 pi t) under
  d = sin(10 x1) + cos(x2), from x(0) = (1, 0.5), with the paper's gains.
plant:
  type: inverted_pendulum     # g, mc, m, l default to Table 1
  g: 9.8
  mc: 1.0
  m: 0.1
  l: 0.5
reference: "sin(0.5*pi*t)"
disturbance: "sin(10*x1) + cos(x2)"
initial_state: {x1: 1.0, x2: 0.5}
controllers:
  - type: proposed
    label: proposed
    source: paper
    note: "gains of Section IV, Simulation 2"
    alpha1: 1
    beta1: 1
    alpha2: 1
    beta2: 1
    m1: 9/5
    m2: 5/9
    n1: 9/5
    n2: 5/9
    k: 2
    h: 0.1
    lambda: 100
    switching: smooth
    derivative_term: printed    # x2 as eq. (33) is printed; 'exact' uses e2
simulation:
  integrator: rk4
  dt: 0.001
  t_final: 10
  control_update: sampled
metrics:
  threshold: 0.01
  mode: first_entry
  effort: l2_samples
output:
  directory: results

name: arm_evidence
description: 'Two-link arm (uniform rods, 1 kg and 1 m each, g = 9.8) regulated to
  q = 0 under d = (0.5 sin 2t, 0.5 cos 2t) from 10^4 initial states with |x0| in [0.01,
  3]: the worst settling time of every controller against its overall bound (fixed-step
  RK4, dt = 1 ms).

  '
plant:
  form: rigid_links
  g: 9.8
  m1: 1.0
  m2: 1.0
  l1: 1.0
  l2: 1.0
  type: two_link_arm
reference:
- '0'
- '0'
disturbance:
- 0.5*sin(2*t)
- 0.5*cos(2*t)
initial_state:
  x1:
  - 1.0
  - -0.5
  x2:
  - 0.5
  - 0.0
controllers:
- label: proposed
  source: paper
  note: Section IV gains on every joint
  alpha1: 1.0
  beta1: 1.0
  alpha2: 1.0
  beta2: 1.0
  m1: 1.8
  m2: 0.5555555555555556
  n1: 1.8
  n2: 0.5555555555555556
  k: 2.0
  h: 0.1
  lambda: 100.0
  switching: smooth
  derivative_term: exact
  exponent_at_one: inner
  type: proposed
- label: polyakov
  source: reconstructed
  note: docs/peers.md#polyakov, every joint
  alpha1: 2.0
  beta1: 2.0
  alpha2: 1.0
  beta2: 1.0
  gamma: 2.1
  type: polyakov
- label: zuo
  source: reconstructed
  note: docs/peers.md#zuo, every joint
  alpha1: 1.0
  beta1: 1.0
  m1n1: 3.0
  p1q1: 0.6
  alpha2: 1.0
  beta2: 1.0
  m2n2: 1.5
  p2q2: 0.5
  gamma: 2.1
  tau: 0.1
  reaching_lemma: pi
  type: zuo
- label: li
  source: reconstructed
  note: docs/peers.md#li, every joint
  k1: 1.0
  a1: 1.5
  k2: 1.0
  a2: 8.0
  alpha: 10.0
  beta: 10.0
  gamma1: 1.5
  gamma2: 0.6666666666666666
  k: 2.1
  rho: 500.0
  type: li
simulation:
  integrator: rk4
  dt: 0.001
  t_final: 10.0
  control_update: sampled
  record_every: 1
metrics:
  threshold: 0.01
  mode: first_entry
  sample_step: null
  window: null
  effort: l2_samples
  norm: euclidean
output:
  directory: results
  figures:
    tracking_error: tracking_error.png
    states: states.png
    phase: phase.png
    control: control.png
  dpi: 200
  format: null
  timeseries: true
evidence:
  n: 10000
  r_min: 0.01
  r_max: 3.0
  seed: 0
  threshold: 0.01
  threshold2: 0.05
  t_max: 10.0

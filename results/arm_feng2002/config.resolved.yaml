name: arm_feng2002
description: 'Feng, Yu & Man (2002) two-link benchmark: point masses m1 = 0.5 kg,
  m2 = 1.5 kg on links r1 = 1 m, r2 = 0.8 m, rotor inertias J1 = J2 = 5 kg m^2, g
  = 9.8; exponential references from q(0) = (1, 1.5), q''(0) = 0; the project''s controllers
  with per-joint Table 2-3 outputs.

  '
plant:
  form: point_masses
  g: 9.8
  m1: 0.5
  m2: 1.5
  r1: 1.0
  r2: 0.8
  J1: 5.0
  J2: 5.0
  type: two_link_arm
reference:
- 1.25 - (7/5)*exp(-t) + (7/20)*exp(-4*t)
- 1.25 + exp(-t) - (1/4)*exp(-4*t)
disturbance:
- '0'
- '0'
initial_state:
  x1:
  - 1.0
  - 1.5
  x2:
  - 0.0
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
- label: super_twisting
  source: user
  note: Levant; c = 2, k1 = 15, k2 = 10 on every joint, as in arm_compare.yaml
  c: 2.0
  k1: 15.0
  k2: 10.0
  type: super_twisting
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

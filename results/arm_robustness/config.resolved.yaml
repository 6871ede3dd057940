name: arm_robustness
description: 'Two-link arm of arm_compare (uniform rods, 1 kg and 1 m each) with the
  true m1, m2, l1, l2 within +-20%, sensor noise (1e-3 rad, 1e-2 rad/s), a 5 ms control
  period with one sample of delay and |u_i| <= 30 N m: the five controllers of arm_compare,
  a Monte Carlo study and the ablation.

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
- sin(0.5*pi*t)
- 0.5*cos(0.5*pi*t)
disturbance:
- 0.5*sin(2*t) + 0.2*sin(q2)
- 0.5*cos(2*t) + 0.2*sin(dq1)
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
- label: super_twisting
  source: user
  note: 'Levant; k1 = 15, k2 = 10 on every joint: Levant''s condition for |d_i''|
    <= 7.6'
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
control:
  period: 0.005
  delay: 1
actuator:
  limit: 30.0
  rate_limit: null
  lag: null
  dead_zone: null
sensor:
  noise: gaussian
  std:
    x1: 0.001
    x2: 0.01
  quantization:
    x1: 0.0
    x2: 0.0
  seed: 1
  measured:
  - x1
  - x2
  estimator: null
metrics:
  threshold: 0.01
  mode: first_entry
  sample_step: 0.001
  window:
  - 0.0
  - 10.0
  effort: l2_samples
  norm: euclidean
output:
  directory: results
  figures:
    tracking_error: tracking_error.png
    control: control.png
  dpi: 200
  format: null
  timeseries: true
uncertainty:
  samples: 32
  seed: 2026
  vary:
    plant.m1: relative(0.2)
    plant.m2: relative(0.2)
    plant.l1: relative(0.2)
    plant.l2: relative(0.2)
  figures:
    box: robustness_box.png
    envelope: robustness_envelope.png
    cdf: robustness_cdf.png
ablation:
  conditions:
  - ideal
  - uncertainty
  - sensor
  - control
  - actuator
  - all
  samples: null

name: sip_robustness
description: 'Simulation 2 (SIP tracking x1d = sin(0.5 pi t) under d = sin(10 x1)
  + cos(x2) from x(0) = (1, 0.5)) with the true plant within +-20% of Table 1, sensor
  noise, a 5 ms control period with one sample of delay and |u| <= 30 N: the four
  controllers of sip_compare and super-twisting, 500 samples, and the ablation.

  '
plant:
  g: 9.8
  mc: 1.0
  m: 0.1
  l: 0.5
  type: inverted_pendulum
reference: sin(0.5*pi*t)
disturbance: sin(10*x1) + cos(x2)
initial_state:
  x1: 1.0
  x2: 0.5
controllers:
- label: proposed
  source: paper
  note: Section IV gains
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
  derivative_term: printed
  exponent_at_one: inner
  type: proposed
- label: polyakov
  source: reconstructed
  note: 'docs/peers.md#polyakov: the natural set whose bound is exactly 8 s'
  alpha1: 2.0
  beta1: 2.0
  alpha2: 1.0
  beta2: 1.0
  gamma: 2.1
  type: polyakov
- label: zuo
  source: reconstructed
  note: 'docs/peers.md#zuo: bound 3 + pi = 6.142 s (pi-lemma for the reaching phase)'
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
  note: 'docs/peers.md#li: bound 5.576 + 0.5 = 6.076 s'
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
  note: 'Levant; k1 = 20, k2 = 25: Levant''s condition for |d''| <= 17.5'
  c: 2.0
  k1: 20.0
  k2: 25.0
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
output:
  directory: results
  figures:
    tracking_error: tracking_error.png
    control: control.png
  dpi: 200
  format: null
  timeseries: true
paper: null
uncertainty:
  samples: 500
  seed: 2026
  vary:
    plant.m: relative(0.2)
    plant.l: relative(0.2)
    plant.mc: relative(0.2)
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

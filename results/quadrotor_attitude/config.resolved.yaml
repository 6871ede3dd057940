name: quadrotor_attitude
description: 'OS4 quadrotor attitude (Bouabdallah & Siegwart 2005), gyroscopic torque
  at omega_r = 30 rad/s, regulated to level from attitude steps under d = 0.3 sin(3t)
  on each axis.

  '
plant:
  Ix: 0.0075
  Iy: 0.0075
  Iz: 0.013
  l: 0.23
  Jr: 6.0e-05
  omega_r: 30.0
  kinematics: full
  type: quadrotor_attitude
reference:
- '0'
- '0'
- '0'
disturbance:
- 0.3*sin(3*t)
- 0.3*sin(3*t + 1)
- 0.3*sin(3*t + 2)
initial_state:
  x1:
  - 0.3
  - -0.2
  - 0.5
  x2:
  - 0.0
  - 0.0
  - 0.0
controllers:
- label: proposed
  source: paper
  note: Section IV gains on every axis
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
  note: docs/peers.md#polyakov, every axis
  alpha1: 2.0
  beta1: 2.0
  alpha2: 1.0
  beta2: 1.0
  gamma: 2.1
  type: polyakov
- label: zuo
  source: reconstructed
  note: docs/peers.md#zuo, every axis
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
  note: docs/peers.md#li, every axis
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
  note: 'Levant; k1 = 15, k2 = 10 on every axis: Levant''s condition for |d_i''| <=
    7.6'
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

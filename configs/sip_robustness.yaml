# The paper's comparison (configs/sip_compare.yaml) under real conditions (issue 12): the
# controllers' model is Table 1's pendulum while the true pendulum's m, l and mc are drawn
# within +-20% of it; the sensors are noisy (std 1e-3 rad on x1, 1e-2 rad/s on x2); the
# controller runs every 5 ms with one sample of delay; the actuator saturates at |u| <= 30 N.
# 500 Monte Carlo samples of the whole, and an ablation (ideal; each non-ideality alone; all
# together) that says which of the paper's comparative claims survive where. Results:
# results/sip_robustness/ROBUSTNESS.md.
#
# The fifth controller is super-twisting (Levant), the usual continuous SMC baseline. Its gains
# k1 = 20, k2 = 25 satisfy Levant's (1998) condition for |d'| <= 17.5 (ffntsm_cli/model/
# controllers/super_twisting.py, super_twisting_rate_bound); here d = sin(10 x1) + cos(x2)
# gives |d'| <= 10 |x2| + |x2'|, within that bound once the transient is over. It has no
# settling-time bound (finite-time, not fixed-time), so its share within the bound is n/a.
name: sip_robustness
description: >
  Simulation 2 (SIP tracking x1d = sin(0.5 pi t) under d = sin(10 x1) + cos(x2) from
  x(0) = (1, 0.5)) with the true plant within +-20% of Table 1, sensor noise, a 5 ms control
  period with one sample of delay and |u| <= 30 N: the four controllers of sip_compare and
  super-twisting, 500 samples, and the ablation.
plant: {type: inverted_pendulum, g: 9.8, mc: 1.0, m: 0.1, l: 0.5}
reference: "sin(0.5*pi*t)"
disturbance: "sin(10*x1) + cos(x2)"
initial_state: {x1: 1.0, x2: 0.5}
controllers:
  - type: proposed
    label: proposed
    source: paper
    note: "Section IV gains"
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
    derivative_term: printed
  - type: polyakov
    label: polyakov
    source: reconstructed
    note: "docs/peers.md#polyakov: the natural set whose bound is exactly 8 s"
    alpha1: 2
    beta1: 2
    alpha2: 1
    beta2: 1
    gamma: 2.1
  - type: zuo
    label: zuo
    source: reconstructed
    note: "docs/peers.md#zuo: bound 3 + pi = 6.142 s (pi-lemma for the reaching phase)"
    alpha1: 1
    beta1: 1
    m1n1: 3
    p1q1: 3/5
    alpha2: 1
    beta2: 1
    m2n2: 3/2
    p2q2: 1/2
    gamma: 2.1
    tau: 0.1
    reaching_lemma: pi
  - type: li
    label: li
    source: reconstructed
    note: "docs/peers.md#li: bound 5.576 + 0.5 = 6.076 s"
    k1: 1
    a1: 3/2
    k2: 1
    a2: 8
    alpha: 10
    beta: 10
    gamma1: 3/2
    gamma2: 2/3
    k: 2.1
    rho: 500
  - type: super_twisting
    label: super_twisting
    source: user
    note: "Levant; k1 = 20, k2 = 25: Levant's condition for |d'| <= 17.5"
    c: 2
    k1: 20
    k2: 25
simulation:
  integrator: rk4
  dt: 0.001
  t_final: 10
  control_update: sampled
sensor:
  noise: gaussian
  std: [0.001, 0.01]
  seed: 1
control:
  period: 0.005
  delay: 1
actuator:
  limit: 30
uncertainty:
  samples: 500
  seed: 2026
  vary:
    plant.m: relative(0.2)
    plant.l: relative(0.2)
    plant.mc: relative(0.2)
ablation:
  conditions: [ideal, uncertainty, sensor, control, actuator, all]
metrics:
  threshold: 0.01
  mode: first_entry
  sample_step: 0.001
  window: [0, 10]
  effort: l2_samples
output:
  directory: results
  figures:
    tracking_error: tracking_error.png
    control: control.png

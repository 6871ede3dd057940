# Issue 13, the fixed-time evidence on n joints (docs/multi_joint.md, "evidence"):
# results/arm_evidence/ (evidence.csv, EVIDENCE.md, settling_vs_x0.png beside the single run).
#
# The arm of configs/arm_compare.yaml (two uniform 1 kg, 1 m links, form rigid_links)
# regulated to q = 0 under a bounded acceleration disturbance |d_i| <= 0.5 rad/s^2, below every
# switching gain (2 for the proposed law, 2.1 for the peers), so that every bound applies.
# Every controller runs from the same initial states x0 = r u, u uniform on the unit sphere of
# R^4 (q1, q2, dq1, dq2), r log-uniform over [r_min, r_max]; the settling time is the first
# sample at which both joints have |e1_i| <= 0.01 rad and |e2_i| <= 0.05 rad/s. The rate band
# is wider than the position band because the sampled control chatters the rates: with 0.01 on
# both, 45 of 100 of Li's trajectories (sign switching, gain 2.1) never entered the band in 10 s,
# their closest approach 1.2 times it, while every trajectory of the other three did.
#
# Fixed step, not adaptive: the n-joint engines have no adaptive integrator, so every state runs
# on the compiled n-joint engine, RK4 at dt = 1 ms with the control sampled and held, and the
# settling time is resolved to 1 ms. The fixed step is stable only where the fixed-time laws'
# gains stay moderate, hence r <= 3 (rad, rad/s) here, not the 1e6 of the one-joint evidence
# (configs/fixed_time_evidence.yaml, adaptive).
#
# n = 10^4 states, as issue 13 asks (the committed results; the run's time is in the README);
# --set evidence.n=1000 gives a tenth of the work for a quick look.
name: arm_evidence
description: >
  Two-link arm (uniform rods, 1 kg and 1 m each, g = 9.8) regulated to q = 0 under
  d = (0.5 sin 2t, 0.5 cos 2t) from 10^4 initial states with |x0| in [0.01, 3]: the worst
  settling time of every controller against its overall bound (fixed-step RK4, dt = 1 ms).
plant: {type: two_link_arm, form: rigid_links, m1: 1.0, m2: 1.0, l1: 1.0, l2: 1.0, g: 9.8}
reference: ["0", "0"]
disturbance: ["0.5*sin(2*t)", "0.5*cos(2*t)"]
initial_state: {x1: [1.0, -0.5], x2: [0.5, 0.0]}   # the ordinary single run (metrics.csv)
controllers:
  - type: proposed
    label: proposed
    source: paper
    note: "Section IV gains on every joint"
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
    derivative_term: exact
  - type: polyakov
    label: polyakov
    source: reconstructed
    note: "docs/peers.md#polyakov, every joint"
    alpha1: 2
    beta1: 2
    alpha2: 1
    beta2: 1
    gamma: 2.1
  - type: zuo
    label: zuo
    source: reconstructed
    note: "docs/peers.md#zuo, every joint"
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
    note: "docs/peers.md#li, every joint"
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
simulation:
  integrator: rk4
  dt: 0.001
  t_final: 10
  control_update: sampled
evidence:
  n: 10000
  r_min: 0.01
  r_max: 3.0
  seed: 0
  threshold: 0.01
  threshold2: 0.05
  t_max: 10.0
metrics:
  threshold: 0.01
  norm: euclidean
  mode: first_entry
output:
  directory: results
  figures:
    tracking_error: tracking_error.png
    states: states.png
    phase: phase.png
    control: control.png

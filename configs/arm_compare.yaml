# Issue 13, a plant of n joints (the grammar: docs/multi_joint.md); results/arm_compare/.
#
# The five controllers of issue 13 (the proposed law, the three reconstructed peers, and
# super-twisting) on a planar two-link arm tracking a smooth joint reference
# under a bounded disturbance, with Table 2- and Table 3-style outputs per joint and for the
# whole arm (convergence of each joint and of |e|; TV and effort per input and summed).
#
# Form of M, C, g: `form: rigid_links`, the standard rigid-link model of Spong, Hutchinson &
# Vidyasagar, Robot Modeling and Control (2006), ch. 7 (ffntsm_cli/model/plants/two_link_arm.py):
# links of mass m_i and length l_i whose centres of mass lie lc_i from their joints, with
# inertias I_i about those centres. Here two uniform rods (lc_i = l_i/2, I_i = m_i l_i^2/12,
# filled in when lc_i and I_i are absent): a neutral arm, 1 kg and 1 m a link, that is no robot
# in particular; it is the form in which a real arm's data is given. Without the rotor inertias
# of Feng et al.'s arm (J1 = J2 = 5 kg m^2, configs/arm_feng2002.yaml, the other form) it
# is light and fast: M's smallest eigenvalue is about 0.07 kg m^2, at q2 = 0.
#
# Disturbance: an acceleration on each joint (q'' = F + B u + d), |d_i| <= 0.7 rad/s^2 below
# every switching gain (2 for the proposed law, 2.1 for the peers), so every bound applies;
# super-twisting's gains rest on a bound of d's derivative instead (its entry below).
name: arm_compare
description: >
  Two-link arm (uniform rods, 1 kg and 1 m each, g = 9.8) tracking q1d = sin(0.5 pi t),
  q2d = 0.5 cos(0.5 pi t) under d = (0.5 sin 2t + 0.2 sin q2, 0.5 cos 2t + 0.2 sin dq1) from
  q(0) = (1, -0.5), q'(0) = (0.5, 0): the five controllers, per joint and overall.
plant: {type: two_link_arm, form: rigid_links, m1: 1.0, m2: 1.0, l1: 1.0, l2: 1.0, g: 9.8}
reference: ["sin(0.5*pi*t)", "0.5*cos(0.5*pi*t)"]
disturbance: ["0.5*sin(2*t) + 0.2*sin(q2)", "0.5*cos(2*t) + 0.2*sin(dq1)"]
initial_state: {x1: [1.0, -0.5], x2: [0.5, 0.0]}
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
    derivative_term: exact   # e2 in (33), so that each s_i obeys (17) (the per-joint identity
                             # test of issue 13); docs/paper-notes.md#the-proposed-controller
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
  - type: super_twisting   # the fifth controller of issue 13
    label: super_twisting
    source: user
    note: "Levant; k1 = 15, k2 = 10 on every joint: Levant's condition for |d_i'| <= 7.6"
    # Levant's (1998) condition k2 > C, k1^2 >= 4 C (k2 + C)/(k2 - C) holds for C up to
    # super_twisting_rate_bound(15, 10) = 7.6 (ffntsm_cli/model/controllers/super_twisting.py).
    # Here d1' = cos(2t) + 0.2 cos(q2) dq2 and d2' = -sin(2t) + 0.2 cos(dq1) ddq1, so
    # |d_i'| <= 1 + 0.2 max(|dq2|, |ddq1|): below 7.6 while |dq2|, |ddq1| < 33 (on this run
    # at most 1.5 rad/s and 12.4 rad/s^2, so C <= 3.5; the largest |d_i'| on the record is
    # 2.2). No settling-time bound: finite-time, not fixed-time (t_max nan in the tables).
    c: 2
    k1: 15
    k2: 10
simulation:
  integrator: rk4
  dt: 0.001
  t_final: 10
  control_update: sampled
metrics:
  threshold: 0.01        # every joint; a list sets one band per joint
  norm: euclidean        # the whole arm's |e| for convergence_time
  mode: first_entry
  sample_step: 0.001
  window: [0, 10]
  effort: l2_samples
output:
  directory: results
  figures:               # one panel per joint in each
    tracking_error: tracking_error.png
    states: states.png
    phase: phase.png
    control: control.png

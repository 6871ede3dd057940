# Issue 13, a plant of n joints (the grammar: docs/multi_joint.md); results/arm_feng2002/.
#
# The nonsingular-terminal-SMC benchmark of Feng, Yu & Man, "Non-singular terminal sliding
# mode control of rigid manipulators", Automatica 38 (2002) 2159-2167: a planar two-link arm
# tracking exponential joint references from q(0) = (1, 1.5), at rest. Here the project's
# controllers (the proposed law with the paper's Section IV gains, the three reconstructed
# peers, super-twisting once it exists) run on that benchmark; Feng et al.'s own controller is
# not among them.
#
# Form of M, C, g: `form: point_masses` (ffntsm_cli/model/plants/two_link_arm.py), because it is
# the benchmark's own parametrisation and writes its numbers as given: point masses m1, m2 at
# the ends of links of lengths r1, r2, and rotor inertias J1, J2 on M's diagonal:
#   M = [[(m1+m2) r1^2 + m2 r2^2 + 2 m2 r1 r2 cos q2 + J1, m2 r2^2 + m2 r1 r2 cos q2],
#        [m2 r2^2 + m2 r1 r2 cos q2,                       m2 r2^2 + J2            ]]
#   C q' = [-m2 r1 r2 sin q2 (2 q1' q2' + q2'^2),  m2 r1 r2 sin q2 q1'^2]   (C in Christoffel form)
#   g = [(m1+m2) r1 g cos q1 + m2 r2 g cos(q1+q2),  m2 r2 g cos(q1+q2)]
# q1 from the horizontal, q2 relative to link 1. Several public reproductions of the benchmark
# write cos q2 in the first entry of g; that g is not the gradient of any potential (the
# unforced arm would not conserve energy: tests/test_two_link_arm.py shows it drift), so the
# plant uses cos q1. Whether Feng et al. printed cos q1 or cos q2 is not checked here (the
# paper is not in the repository).
#
# Disturbance: none (the nominal benchmark). Feng et al.'s uncertainty or disturbance setting,
# if any, is not reproduced; add it here once checked against the paper.
name: arm_feng2002
description: >
  Feng, Yu & Man (2002) two-link benchmark: point masses m1 = 0.5 kg, m2 = 1.5 kg on links
  r1 = 1 m, r2 = 0.8 m, rotor inertias J1 = J2 = 5 kg m^2, g = 9.8; exponential references
  from q(0) = (1, 1.5), q'(0) = 0; the project's controllers with per-joint Table 2-3 outputs.
plant: {type: two_link_arm, form: point_masses, m1: 0.5, m2: 1.5, r1: 1.0, r2: 0.8,
        J1: 5.0, J2: 5.0, g: 9.8}
reference:
  q1: "1.25 - (7/5)*exp(-t) + (7/20)*exp(-4*t)"    # qr1(0) = 0.2, qr1'(0) = 0
  q2: "1.25 + exp(-t) - (1/4)*exp(-4*t)"           # qr2(0) = 2.0, qr2'(0) = 0
disturbance: ["0", "0"]
initial_state: {x1: [1.0, 1.5], x2: [0.0, 0.0]}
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
    derivative_term: exact   # e2 in (33): with a moving reference the printed x2 leaves a
                             # residual (docs/paper-notes.md#the-proposed-controller)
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
    note: "Levant; c = 2, k1 = 15, k2 = 10 on every joint, as in arm_compare.yaml"
    # No disturbance here (d' = 0): Levant's (1998) condition holds for any positive gains
    # (ffntsm_cli/model/controllers/super_twisting.py, super_twisting_condition). No
    # settling-time bound: finite-time, not fixed-time (t_max nan in the tables).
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
  effort: l2_samples
output:
  directory: results

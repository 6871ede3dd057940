# Issue 13, the robustness study on n joints (docs/multi_joint.md, "The realistic loop" and
# "uncertainty"); its results are in results/arm_robustness/.
#
# The five controllers of configs/arm_compare.yaml (same gains, same reference, disturbance
# and initial state) under every non-ideality at once, and the ablation (ideal; each alone;
# all together), as configs/sip_robustness.yaml does for one joint:
# - the true arm's m1, m2, l1, l2 drawn within +-20% of the file's (uniform rods: lc_i and I_i
#   follow l_i and m_i); the controllers keep the file's arm as their model;
# - sensor noise: gaussian, std 1e-3 rad on q1, q2 and 1e-2 rad/s on dq1, dq2 (noise channels
#   2j and 2j+1 of joint j, counter-based: the same seed gives the same run);
# - a 5 ms control period (5 steps of dt) with one sample of delay;
# - |u_i| <= 30 N m on both joint torques (the ideal run of arm_compare asks up to 56 N m:
#   zuo; 32 N m: polyakov).
# Runs on the numpy n-joint loop (engine/joint_realistic.py; manifest.json says so).
name: arm_robustness
description: >
  Two-link arm of arm_compare (uniform rods, 1 kg and 1 m each) with the true m1, m2, l1, l2
  within +-20%, sensor noise (1e-3 rad, 1e-2 rad/s), a 5 ms control period with one sample of
  delay and |u_i| <= 30 N m: the five controllers of arm_compare, a Monte Carlo study and the
  ablation.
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
sensor:
  noise: gaussian
  std: {x1: 0.001, x2: 0.01}
  seed: 1
control:
  period: 0.005
  delay: 1
actuator:
  limit: 30
uncertainty:
  samples: 32
  seed: 2026
  vary:
    plant.m1: relative(0.2)
    plant.m2: relative(0.2)
    plant.l1: relative(0.2)
    plant.l2: relative(0.2)
ablation:
  conditions: [ideal, uncertainty, sensor, control, actuator, all]
metrics:
  threshold: 0.01
  norm: euclidean
  mode: first_entry
  sample_step: 0.001
  window: [0, 10]
  effort: l2_samples
output:
  directory: results
  figures:
    tracking_error: tracking_error.png
    control: control.png

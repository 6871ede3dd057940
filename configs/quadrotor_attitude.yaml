# Issue 13, a plant of n joints (the grammar: docs/multi_joint.md); results/quadrotor_attitude/.
#
# A quadrotor's roll, pitch and yaw regulated back to level from a set of attitude steps, by
# the project's five controllers (super-twisting last) with per-joint outputs. The plant
# (ffntsm_cli/model/plants/quadrotor_attitude.py) is the rigid body in Z-Y-X Euler angles with
# the rotors' gyroscopic torque, kinematics: full (body rates w = W(eta) eta', exact at every
# attitude with |theta| < pi/2; small_angle, w = eta', is Bouabdallah's printed model). Inputs
# u = (U2, U3, U4): roll and pitch thrust differences (N) at the arm l, yaw torque (N m).
# Parameters: the OS4 quadrotor of Bouabdallah & Siegwart (ICRA 2005) and Bouabdallah's thesis
# (EPFL 2007): Ix = Iy = 7.5e-3, Iz = 1.3e-2 kg m^2, l = 0.23 m, Jr = 6e-5 kg m^2. The residual
# rotor speed omega_r is not in those sources; 30 rad/s is what a 0.01 N m yaw torque takes
# near OS4's hover speed (the plant's docstring derives it), held constant over the run.
#
# The steps: regulation to level (reference 0) from the initial attitude; the sweep at the
# end (commented out) lists four steps, from small to large (pitch 1.2 rad is within
# |theta| < pi/2, where B is invertible). Disturbance: an angular acceleration on each axis, |d_i| <= 0.3 rad/s^2, below
# every switching gain.
name: quadrotor_attitude
description: >
  OS4 quadrotor attitude (Bouabdallah & Siegwart 2005), gyroscopic torque at omega_r = 30
  rad/s, regulated to level from attitude steps under d = 0.3 sin(3t) on each axis.
plant: {type: quadrotor_attitude, Ix: 7.5e-3, Iy: 7.5e-3, Iz: 1.3e-2, l: 0.23, Jr: 6.0e-5,
        omega_r: 30, kinematics: full}
reference: {phi: "0", theta: "0", psi: "0"}
disturbance: {phi: "0.3*sin(3*t)", theta: "0.3*sin(3*t + 1)", psi: "0.3*sin(3*t + 2)"}
initial_state: {x1: [0.3, -0.2, 0.5], x2: [0.0, 0.0, 0.0]}   # rad, rad/s
controllers:
  - type: proposed
    label: proposed
    source: paper
    note: "Section IV gains on every axis"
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
    derivative_term: exact   # the reference is constant: both readings of (33) agree
  - type: polyakov
    label: polyakov
    source: reconstructed
    note: "docs/peers.md#polyakov, every axis"
    alpha1: 2
    beta1: 2
    alpha2: 1
    beta2: 1
    gamma: 2.1
  - type: zuo
    label: zuo
    source: reconstructed
    note: "docs/peers.md#zuo, every axis"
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
    note: "docs/peers.md#li, every axis"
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
    note: "Levant; k1 = 15, k2 = 10 on every axis: Levant's condition for |d_i'| <= 7.6"
    # Levant's (1998) condition k2 > C, k1^2 >= 4 C (k2 + C)/(k2 - C) holds for C up to
    # super_twisting_rate_bound(15, 10) = 7.6 (ffntsm_cli/model/controllers/super_twisting.py);
    # here |d_i'| = |0.9 cos(3t + ...)| <= 0.9. No settling-time bound: finite-time, not
    # fixed-time (t_max nan in the tables).
    c: 2
    k1: 15
    k2: 10
simulation:
  integrator: rk4
  dt: 0.001
  t_final: 10
  control_update: sampled
metrics:
  threshold: 0.01        # rad, every axis
  norm: euclidean
  mode: first_entry
output:
  directory: results
# The four steps, from small to large, as a sweep: uncomment and run `ffntsm sweep` (with the
# section, `ffntsm run` refuses the file); or one step at a time with --set:
#   ffntsm run configs/quadrotor_attitude.yaml --set initial_state.x1=[1.2,1.2,3.0]
# sweep:                   # ffntsm sweep: the four steps, paired axis by axis
#   mode: zip
#   over:
#     initial_state.x1.0: [0.3, 0.6, 1.0, 1.2]     # roll step, rad
#     initial_state.x1.1: [-0.2, -0.4, -0.8, 1.2]  # pitch step, rad
#     initial_state.x1.2: [0.5, 1.0, 2.0, 3.0]     # yaw step, rad
#   metric: convergence_time

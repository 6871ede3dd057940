# A gain sweep of the proposed controller on Simulation 2 (`ffntsm sweep configs/sweep_gains.yaml`).
#
# The sliding-surface gains alpha1 (11 values) and beta1 (2 values) of eq. (32) on a grid: 22
# runs of 10 s at 1 ms, in parallel on every core. Writes results/sweep_gains_sweep/: sweep.csv
# (one row per point: the two gains and every metric of metrics.csv) and
# figures/sweep_convergence_time.png (a map over both gains). The paper's gains are the point
# alpha1 = 1, beta1 = 1.
name: sweep_gains
description: >
  Simulation 2 (SIP tracking sin(0.5 pi t) under d = sin(10 x1) + cos(x2) from x(0) = (1, 0.5))
  with the proposed controller, over the sliding-surface gains alpha1 and beta1.
plant: {type: inverted_pendulum, g: 9.8, mc: 1.0, m: 0.1, l: 0.5}
reference: "sin(0.5*pi*t)"
disturbance: "sin(10*x1) + cos(x2)"
initial_state: {x1: 1.0, x2: 0.5}
controllers:
  - type: proposed
    label: proposed
    source: paper
    note: "Section IV gains, alpha1 and beta1 swept"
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
simulation:
  integrator: rk4
  dt: 0.001
  t_final: 10
metrics:
  threshold: 0.01
  mode: first_entry
sweep:
  mode: grid                          # grid | zip | random (random: samples, seed)
  over:
    controllers.0.alpha1: "linspace(0.5, 3, 11)"
    controllers.0.beta1: [1, 2]
  metric: convergence_time            # the metric summarised and plotted
  plot: true

# The paper's proposed controller and Polyakov's on the example plant `mass_spring_damper`.
# Needs the plugin installed: pip install -e examples/custom_plant
name: msd_tracking
plant: {type: mass_spring_damper, m: 2.0, k: 8.0, c: 0.5, x_max: 5.0}
reference: "sin(t)"
disturbance: "0.3*sin(3*t)"
initial_state: {x1: 1.5, x2: 0.0}
controllers:
  - type: proposed
    label: proposed
    m1: 9/5
    m2: 5/9
    n1: 9/5
    n2: 5/9
  - type: polyakov
    label: polyakov
    alpha1: 2
    beta1: 2
    gamma: 2.1
simulation: {dt: 0.001, t_final: 8}
output:
  figures: {tracking_error: tracking_error.png, states: states.png}

# The proposed controller against the example plugin `linear_smc` on the paper's pendulum.
# Needs the plugin installed: pip install -e examples/custom_controller
name: linear_smc_compare
plant: {type: inverted_pendulum}
reference: "sin(0.5*pi*t)"
disturbance: "sin(10*x1) + cos(x2)"
initial_state: {x1: 1.0, x2: 0.5}
controllers:
  - type: proposed
    label: proposed
    source: paper
    m1: 9/5
    m2: 5/9
    n1: 9/5
    n2: 5/9
  - type: linear_smc
    label: linear_smc
    c: 2.5
    k: 2.1
    phi: 0.01
simulation: {dt: 0.001, t_final: 5}
output:
  figures: {tracking_error: tracking_error.png, control: control.png}

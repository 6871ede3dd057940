name: bad
plant: {type: quadrotor_attitude}
reference: ["0", "0", "0"]
initial_state: {x1: [0, 1.6, 0], x2: [0, 0, 0]}
controllers:
  - type: proposed
    label: proposed
simulation: {dt: 0.001, t_final: 1}
# expect: error: tests/bad_configs/joints_outside_region.yaml:4:25 initial_state.x1[1] = 1.6: must lie in the valid region |theta| < pi/2 (pitch), finite states (joint theta)

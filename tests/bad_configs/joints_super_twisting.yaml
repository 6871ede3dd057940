name: bad
plant: {type: two_link_arm}
reference: ["sin(t)", "cos(t)"]
initial_state: {x1: [1.0, -0.5], x2: [0.0, 0.0]}
controllers:
  - type: super_twisting
    label: st
simulation: {dt: 0.001, t_final: 1}
# expect: error: tests/bad_configs/joints_super_twisting.yaml:6:11 controllers[0].type = 'super_twisting': super_twisting has controller states (v): not supported on n joints yet

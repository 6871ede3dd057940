name: bad
plant: {type: two_link_arm}
reference: ["sin(t)", "cos(t)"]
initial_state: {x1: [1.0, -0.5], x2: [0.0, 0.0]}
controllers:
  - type: super_twisting
    label: st
    k2: [10, -1]
simulation: {dt: 0.001, t_final: 1}
# expect: error: tests/bad_configs/joints_super_twisting.yaml:8:14 controllers[0].k2[1] = -1: must satisfy 0 < k2 (super-twisting, Levant 1998: k2 > C = sup|d'|) (joint q2)

name: bad
plant: {type: two_link_arm}
reference: {q1: "sin(t)", q2: "cos(t)"}
initial_state: {q1: {x1: 1.0, x2: 0.0}, q3: {x1: 1.5, x2: 0.0}}
controllers:
  - type: proposed
    label: proposed
simulation: {dt: 0.001, t_final: 1}
# expect: error: tests/bad_configs/joints_state_map_missing.yaml:4:16 initial_state: unknown joint q3 (joints: q1, q2)

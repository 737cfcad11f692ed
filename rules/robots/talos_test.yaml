# Cases for rules/robots/talos.aff (see rules/table1_test.yaml for the format).
rules: talos.aff
cases:
  - name: a 9 cm pole is too thick for the Talos gripper
    primitive: {type: cylinder, axis: [0, 0, 1], radius: 0.045, length: 1.0, height: 1.0}
    expect_not: [Grasp, Hold]
  - name: a broom stick is grasped and held
    primitive: {type: cylinder, axis: [0, 0, 1], radius: 0.012, length: 1.2, height: 0.8}
    expect: [Grasp, Hold]
  - name: a box 70 cm wide is beyond Talos' two-hand span (60 cm)
    primitive: {type: plane, normal: [0, -1, 0], area: 0.28, extent: [0.7, 0.4], height: 0.2}
    expect: [Push]
    expect_not: [Lift]

# Cases for rules/robots/armar3.aff (see rules/table1_test.yaml for the format).
rules: armar3.aff
cases:
  - name: a rail at 60 cm is too low for the wheeled platform
    primitive: {type: cylinder, axis: [1, 0, 0], radius: 0.02, length: 1.0, height: 0.6}
    expect: [Grasp]
    expect_not: [Hold]
  - name: a 9 cm pole fits the five-fingered hand
    primitive: {type: cylinder, axis: [0, 0, 1], radius: 0.045, length: 1.0, height: 1.0}
    expect: [Grasp, Hold]
  - name: a box 70 cm wide is still liftable
    primitive: {type: plane, normal: [0, -1, 0], area: 0.28, extent: [0.7, 0.4], height: 0.2}
    expect: [Push, Lift]

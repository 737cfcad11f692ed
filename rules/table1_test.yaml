# Cases for rules/table1.aff, Table I as printed (run by tests/engine/test_rule_suites.py; see
# rules/whole_body_test.yaml for the format). They pin what the printed conditions mean for
# the reference robot, including where they differ from our rules (whole_body.aff): those
# cases are marked "as printed".
rules: table1.aff
cases:
  - name: floor supports
    primitive: {type: plane, normal: [0, 0, 1], area: 12.0, extent: [4, 3], height: 0.0}
    expect: [Support]
    expect_not: [Lean, Push, Grasp]
  - name: a floor seen upside down (normal pointing down) does not support
    primitive: {type: plane, normal: [0, 0, -1], area: 12.0, extent: [4, 3], height: 2.5}
    expect_not: [Support]
  - name: wall is for leaning, too big to push (a > lambda_13)
    primitive: {type: plane, normal: [0, -1, 0], area: 10.0, extent: [4, 2.5], height: 1.25}
    expect: [Lean]
    expect_not: [Push, Lift, Support]
  - name: box front is pushed and lifted
    primitive: {type: plane, normal: [0, -1, 0], area: 0.2, extent: [0.5, 0.4], height: 0.2}
    expect: [Push, Lift]
  - name: as printed, an attached box front is pushed and lifted too (no free-standing condition)
    primitive: {type: plane, normal: [0, -1, 0], area: 0.2, extent: [0.5, 0.4], height: 0.2}
    extra: {free_standing: false}
    expect: [Push, Lift]
  - name: as printed, a table top is lifted (planar Lift bounds only the area)
    primitive: {type: plane, normal: [0, 0, 1], area: 0.3, extent: [0.6, 0.5], height: 0.75}
    expect: [Support, Lift]
  - name: as printed, a low wide box side is leaned on (no height condition)
    primitive: {type: plane, normal: [0, -1, 0], area: 0.4, extent: [1.0, 0.4], height: 0.2}
    expect: [Lean, Push, Lift]
  - name: planar Grasp is an area range (a in [lambda_3, lambda_4])
    primitive: {type: plane, normal: [0, -1, 0], area: 0.016, extent: [0.8, 0.02], height: 1.0}
    expect: [Grasp]
  - name: a plane smaller than a finger-wide strip is not grasped (a < lambda_3)
    primitive: {type: plane, normal: [0, -1, 0], area: 0.0005, extent: [0.05, 0.01], height: 1.0}
    expect_not: [Grasp]
  - name: a short bar is grasped, lifted and, at 30 cm, held
    primitive: {type: cylinder, axis: [1, 0, 0], radius: 0.02, length: 0.3, height: 1.0}
    expect: [Grasp, Hold, Lift]
  - name: as printed, a long rail is held but not grasped (length <= lambda_7)
    primitive: {type: cylinder, axis: [1, 0, 0], radius: 0.02, length: 1.2, height: 1.0}
    expect: [Hold]
    expect_not: [Grasp, Push]
  - name: as printed, a slanted pipe is held at any angle and height
    primitive: {type: cylinder, axis: [0.6, 0, 0.8], radius: 0.03, length: 1.0, height: 2.5}
    expect: [Hold]
  - name: a thick column is neither grasped, held nor pushed (cylinders are not pushed)
    primitive: {type: cylinder, axis: [0, 0, 1], radius: 0.15, length: 0.8, height: 0.4}
    expect_not: [Grasp, Hold, Push, Lift]
  - name: a bucket is lifted (r <= lambda_15, length <= lambda_16)
    primitive: {type: cylinder, axis: [0, 0, 1], radius: 0.15, length: 0.35, height: 0.2}
    expect: [Lift]
    expect_not: [Grasp, Hold, Push]
  - name: tennis ball
    primitive: {type: sphere, radius: 0.033, height: 0.8}
    expect: [Grasp, Lift]
    expect_not: [Push]
  - name: a ball wider than both hands is not lifted
    primitive: {type: sphere, radius: 0.5, height: 0.5}
    expect_not: [Lift, Grasp, Push]
  - name: z is not up here
    up: [0, 1, 0]
    primitive: {type: plane, normal: [0, 1, 0], area: 12.0, extent: [4, 3],
                axes: [[1, 0, 0], [0, 0, 1]], height: 0.0}
    expect: [Support]

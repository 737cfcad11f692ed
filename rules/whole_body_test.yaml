# Cases for rules/whole_body.aff (run by tests/engine/test_rule_suites.py): our rules. These
# were the cases of table1.aff when it carried our improvements; rules/table1_test.yaml has the
# printed table's.
# Each case: one primitive (type + fields of afford.geometry.primitives, SI units), the
# affordances it must get (`expect`) and must not get (`expect_not`); optional `extra`
# (per-primitive values such as free_standing) and `up`.
rules: whole_body.aff
cases:
  - name: floor supports
    primitive: {type: plane, normal: [0, 0, 1], area: 12.0, extent: [4, 3], height: 0.0}
    expect: [Support]
    expect_not: [Lean, Push, Lift, Grasp]
  - name: a floor seen upside down (normal pointing down) does not support
    primitive: {type: plane, normal: [0, 0, -1], area: 12.0, extent: [4, 3], height: 2.5}
    expect_not: [Support]
  - name: wall is for leaning, too big to push
    primitive: {type: plane, normal: [0, -1, 0], area: 10.0, extent: [4, 2.5], height: 1.25}
    expect: [Lean]
    expect_not: [Push, Lift, Support]
  - name: box front is pushed and lifted
    primitive: {type: plane, normal: [0, -1, 0], area: 0.2, extent: [0.5, 0.4], height: 0.2}
    expect: [Push, Lift]
  - name: attached box front is neither
    primitive: {type: plane, normal: [0, -1, 0], area: 0.2, extent: [0.5, 0.4], height: 0.2}
    extra: {free_standing: false}
    expect_not: [Push, Lift]
  - name: table top (no Lift on horizontal faces)
    primitive: {type: plane, normal: [0, 0, 1], area: 0.6, extent: [1.0, 0.6], height: 0.75}
    expect: [Support]
    expect_not: [Lift]
  - name: shelf board edge is graspable (a strip that fits the hand)
    primitive: {type: plane, normal: [0, -1, 0], area: 0.016, extent: [0.8, 0.02], height: 1.0}
    expect: [Grasp]
  - name: horizontal rail at hip height is held
    primitive: {type: cylinder, axis: [1, 0, 0], radius: 0.02, length: 1.2, height: 1.0}
    expect: [Grasp, Hold]
    expect_not: [Push]
  - name: thick column is pushed, not grasped
    primitive: {type: cylinder, axis: [0, 0, 1], radius: 0.15, length: 0.8, height: 0.4}
    expect: [Push]
    expect_not: [Grasp, Hold]
  - name: tennis ball
    primitive: {type: sphere, radius: 0.033, height: 0.8}
    expect: [Grasp, Lift]
    expect_not: [Push]
  - name: z is not up here
    up: [0, 1, 0]
    primitive: {type: plane, normal: [0, 1, 0], area: 12.0, extent: [4, 3],
                axes: [[1, 0, 0], [0, 0, 1]], height: 0.0}
    expect: [Support]

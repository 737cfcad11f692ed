# Five steps (rise 17 cm, going 28 cm, 1 m wide) with a side wall and a wall-mounted handrail
# (afford demo --scene staircase). World frame: z up, the stairs climb along +y.
schema: afford.expect/1
scene: generated:staircase?seed=0&views=3
expect:
  - name: the floor supports
    select: {shape: plane, normal: up, within: 5 deg, height: [-5 cm, 5 cm], area: [1 m^2, null]}
    must: [Support]
    must_not: [Manipulation]

  - name: every tread supports a foot
    count:
      select: {shape: plane, normal: up, within: 5 deg, height: [0.1, 0.9]}
      with: Support
      at_least: 5

  - name: no riser or stair side is pushed or lifted
    count:
      select: {shape: plane, normal: horizontal, height: [0.0, 0.9], extent: [null, 2 m]}
      with: Manipulation
      at_most: 0

  - name: the side wall is leant on
    select: {shape: plane, normal: horizontal, contains: [0.5, 0.25, 1.6]}
    must: [Lean]
    must_not: [Push, Lift]

  - name: the sloping handrail is held and grasped
    select: {shape: cylinder, axis: horizontal, within: 45 deg, radius: [1 cm, 3 cm]}
    must: [Hold, Grasp]
    must_not: [Push, Lift]

# A half-cylinder tunnel (r = 1.8 m) seen from inside (afford demo --scene tunnel): flat floor,
# two pipes along the wall, a handrail on posts. World frame: z up, the tunnel runs along y.
schema: afford.expect/1
scene: generated:tunnel?seed=0&views=3
expect:
  - name: the floor supports
    select: {shape: plane, normal: up, within: 5 deg, area: [2 m^2, null]}
    must: [Support]
    must_not: [Manipulation]

  - name: one can lean against the curved tunnel wall
    select: {shape: cylinder, radius: [1.5 m, 2.1 m]}
    must: [Lean]
    must_not: [Manipulation]
    xfail: rules/table1.aff (the paper's Table I) has Lean for planes only; a concave wall is a cylinder

  - name: the handrail is held and grasped
    select: {shape: cylinder, axis: horizontal, radius: [1 cm, 3 cm], height: [0.8, 1.2]}
    must: [Hold, Grasp]
    must_not: [Push, Lift]

  - name: the thin wall pipe is held for balance
    select: {shape: cylinder, axis: horizontal, radius: [4 cm, 6 cm], height: [1.2, 1.6]}
    must: [Hold]
    must_not: [Push, Lift]

  - name: nothing fixed in a tunnel is lifted
    count:
      select: {shape: cylinder, axis: horizontal, radius: [1 cm, 10 cm]}
      with: Lift
      at_most: 0

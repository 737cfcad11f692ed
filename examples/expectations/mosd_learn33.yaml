# mOSD learn33 (recorded; research-only data, never copied here): a table top cropped from its
# room with a bowl, a round tin, a big pot and two mugs. Camera optical frame; up from the
# manifest. Points are recorded points on each object; heights are above the table (the only
# support in view).
schema: afford.expect/1
scene: ../../../shared/scenes/mosd_learn33
expect:
  - name: the table top supports
    select: {shape: plane, normal: up, within: 10 deg, area: [0.5 m^2, null]}
    must: [Support]
    must_not: [Manipulation]

  - name: the green mug can be grasped
    select: {shape: cylinder, contains: [0.121, 0.129, 0.732]}
    must: [Grasp]
    may: [Lift, Push]
    must_not: [Stabilization]

  - name: the red mug can be grasped
    select: {shape: cylinder, contains: [0.203, 0.058, 0.837]}
    must: [Grasp]
    may: [Lift, Push]
    must_not: [Stabilization]

  - name: the big pot can be lifted
    select: {contains: [-0.021, 0.004, 0.869]}
    must: [Lift]
    xfail: >-
      the two primitives at the pot's point get no Lift (on the points path, until session 9,
      no primitive was fitted to the pot at all)

  - name: four of the five objects can be lifted
    count:
      select: {radius: [2 cm, 15 cm]}
      with: Lift
      at_least: 4
    # passes on the default path (the grid path with its clutter stages, session 9); the
    # points path fits only the two mugs (as cylinders), not the bowl, the tin or the pot

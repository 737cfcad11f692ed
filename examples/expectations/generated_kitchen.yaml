# A kitchen sideboard against a wall (afford demo --scene kitchen): counter top at 0.9 m, two
# doors with handles, a mug (r = 4 cm) and a ball (r = 7 cm) on the counter. World frame: z up.
schema: afford.expect/1
scene: generated:kitchen?seed=0&views=3
expect:
  - name: the counter top supports
    select: {shape: plane, normal: up, within: 5 deg, height: [0.85, 0.95], area: [0.5 m^2, null]}
    must: [Support]
    must_not: [Push, Lift]

  - name: the mug can be grasped
    select: {shape: cylinder, radius: [3 cm, 5 cm], contains: [0.35, 0.31, 0.95]}
    must: [Grasp]
    may: [Lift, Push]
    must_not: [Stabilization]

  - name: the ball on the counter can be picked up
    select: {shape: sphere, radius: [5 cm, 9 cm]}
    must: [Lift]
    must_not: [Stabilization]

  - name: the door handles are grasped, not lifted off
    count:
      select: {shape: cylinder, axis: horizontal, radius: [0.5 cm, 2 cm], height: [0.7, 0.85]}
      with: Grasp
      at_least: 2

  - name: the doors are not lifted
    select: {shape: plane, normal: horizontal, height: [0.4, 0.6], area: [0.3 m^2, 0.7 m^2]}
    must_not: [Lift]

  - name: one can lean against the wall
    select: {shape: plane, normal: horizontal, contains: [0.0, 0.6, 1.3]}
    must: [Lean]
    must_not: [Push, Lift]

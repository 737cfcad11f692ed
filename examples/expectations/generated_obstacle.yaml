# The paper's Sec. III arrangement (afford demo --scene obstacle): floor, wall, a chair, a box,
# a pipe on two posts and a ball. World frame: z up, floor at z = 0, the wall at y = 2 m.
# Written from what a person sees there (geometry in geometry/synthetic/_scenes.py), not from
# what afford outputs.
schema: afford.expect/1
scene: generated:obstacle?seed=0&views=3
expect:
  - name: the floor supports
    select: {shape: plane, normal: up, within: 5 deg, area: [4 m^2, null], height: [-5 cm, 5 cm]}
    must: [Support]
    must_not: [Manipulation]

  - name: one can lean against the wall
    select: {shape: plane, normal: horizontal, contains: [1.5, 2.0, 1.8]}
    must: [Lean]
    must_not: [Push, Lift, Support]

  - name: the chair seat supports
    select: {shape: plane, normal: up, contains: [-0.9, 0.7, 0.45]}
    must: [Support]
    must_not: [Lean]

  - name: the chair can be pushed by its backrest
    select: {shape: plane, normal: horizontal, contains: [-0.97, 0.90, 0.70]}
    must: [Push]

  - name: the box can be pushed and lifted by its front
    select: {shape: plane, normal: horizontal, contains: [0.7, 0.6, 0.2]}
    must: [Push, Lift]
    must_not: [Support]

  - name: the box top supports a hand
    select: {shape: plane, normal: up, contains: [0.7, 0.8, 0.4]}
    must: [Support]

  - name: the pipe is held and grasped, never moved
    select: {shape: cylinder, axis: horizontal, radius: [3 cm, 6 cm], contains: [0.0, 1.455, 1.0]}
    must: [Hold, Grasp]
    must_not: [Push, Lift]

  - name: the pipe's posts are held, not lifted
    count:
      select: {shape: cylinder, axis: up, within: 10 deg, radius: [1 cm, 3 cm], height: [0.3, 0.7]}
      with: Hold
      at_least: 1

  - name: the ball can be pushed and lifted, but not stood on
    select: {shape: sphere, radius: [8 cm, 14 cm], contains: [0.1, 0.25, 0.11], tolerance: 12 cm}
    must: [Push, Lift]
    must_not: [Stabilization]

  - name: at least three chair legs are seen as vertical cylinders
    count:
      select: {shape: cylinder, axis: up, within: 10 deg, radius: [1 cm, 2.5 cm], height: [0.1, 0.35]}
      at_least: 3

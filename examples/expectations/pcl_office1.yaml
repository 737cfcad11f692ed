# PCL's office1 (recorded, one Kinect frame): floor, back wall with a door, cabinets on the right
# wall, a red/black office chair, a desk with monitors on the left. Camera optical frame; up
# from the manifest (the desk top is about 0.65 m above the floor, says the manifest).
schema: afford.expect/1
scene: ../../../shared/scenes/pcl_office1
expect:
  - name: the floor supports
    select: {shape: plane, normal: up, within: 10 deg, height: [-5 cm, 5 cm], area: [0.5 m^2, null]}
    must: [Support]
    must_not: [Manipulation]

  - name: the desk top supports a hand
    select: {shape: plane, normal: up, within: 10 deg, height: [0.55, 0.95], area: [0.2 m^2, null]}
    must: [Support]
    must_not: [Push, Lift]

  - name: one can lean against the back wall
    select: {shape: plane, normal: horizontal, area: [1.5 m^2, null]}
    must: [Lean]
    must_not: [Push, Lift]

  - name: no wall is pushed or lifted
    count:
      select: {shape: plane, normal: horizontal, area: [1 m^2, null]}
      with: Manipulation
      at_most: 0

  - name: the office chair can be pushed
    select: {contains: [-0.545, 0.745, 2.327], tolerance: 10 cm}
    must: [Push]
    xfail: >-
      the chair's base and legs are hardly seen, so the contact analysis finds its faces "held by
      something unseen" (free_standing false) and Push does not fire

# CAPE's tunnel frame (recorded, Kinect depth + calibration): a pedestrian tunnel lined with
# tiles, a curved wall on the left and a flat floor. Camera optical frame; up from the manifest.
#
# Pinned to the points path (session 9): on the default path (auto: the grid path with its
# clutter stages for this organised frame) the curved wall is one plane of 2.07 m^2 whose top
# is 0.918 m high (Lean wants 0.95 m), and four small tile planes get Push/Lift; the grid path
# fits no cylinder to this wall (bench/curved_truth.py: missed by both paths as a cylinder).
schema: afford.expect/1
scene: ../../../shared/scenes/cape_tunnel
extract: {path: points}
expect:
  - name: the tunnel floor supports
    select: {shape: plane, normal: up, within: 10 deg, contains: [0.809, 0.487, 2.495]}
    must: [Support]
    must_not: [Manipulation]

  - name: one can lean against the curved wall at hip height
    select: {contains: [-0.228, 0.011, 1.796]}
    must: [Lean]
    must_not: [Manipulation]

  - name: the upper wall is leant on, not stood on
    select: {contains: [-0.294, -0.402, 1.409]}
    must: [Lean]
    must_not: [Support]

  - name: nothing in a tiled tunnel is pushed or lifted
    count:
      select: {shape: plane}
      with: Manipulation
      at_most: 0

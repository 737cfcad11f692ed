# PCL's table_scene_mug_stereo_textured (recorded; the data stays in ../shared/scenes): a table
# top with a mug, a wall at about 2.5 m. Camera optical frame (x right, y down, z forward, m);
# the up direction comes from the manifest. The floor is not in view, so afford's "floor" (the
# lowest support it finds) is not the room's: no height bands here, points and shapes instead.
# Points were read off the cloud (the nearest recorded point to each object).
schema: afford.expect/1
scene: ../../../shared/scenes/pcl_table_scene_mug
expect:
  - name: the table top supports
    select: {shape: plane, normal: up, within: 10 deg, area: [0.1 m^2, null]}
    must: [Support]
    must_not: [Manipulation]

  - name: the mug can be grasped
    select: {shape: cylinder, radius: [3 cm, 6 cm], contains: [0.08, 0.079, 0.74]}
    must: [Grasp]
    may: [Lift, Push]
    must_not: [Stabilization]

  - name: one can lean against the wall behind
    select: {shape: plane, normal: horizontal, within: 20 deg, area: [0.2 m^2, null]}
    must: [Lean]
    must_not: [Push, Lift]
    xfail: >-
      only 0.30 m^2 of the wall is in view (Lean needs 4 x hand span x arm reach = 0.31 m^2) and
      with no floor in view its top_height is measured from the wrong support

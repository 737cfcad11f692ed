"""Built-in synthetic scenes with exact ground truth, seen by simulated Kinect v1 cameras.

The paper's scenes are built from primitives in a world frame with z up (metres, floor at z = 0):

- ``"obstacle"`` (Sec. III): 4 x 4 m floor, wall, chair (seat, backrest, 4 legs r = 1.5 cm),
  box 0.5 x 0.4 x 0.4 m (top, front, left, right faces), horizontal pipe r = 4.5 cm, 1.5 m long
  at 1 m on two posts (r = 2 cm), ball r = 11 cm on the floor.
- ``"tunnel"``: concave half-cylinder wall r = 1.8 m seen from inside, flat floor, two pipes along
  the wall (r = 8 and 5 cm), handrail r = 2 cm on three posts.
- ``"staircase"``: 5 steps (tread and riser planes, top landing), the open stepped side as one
  plane, side wall, wall-mounted handrail r = 2 cm, floor.
- ``"kitchen"``: sideboard against a wall (counter top, carcass front and sides, two doors 2 cm
  proud of the carcass), door handles (horizontal cylinders r = 1 cm), mug (open cylinder
  r = 4 cm, h = 10 cm) and ball (r = 7 cm) on the counter, floor.

Each view is ray-cast exactly (vectorised numpy: bounded rectangles, open finite cylinders,
spheres; each piece is tested only on the pixels its projected bounding box covers), then the
Kinect model of :mod:`afford.geometry.noise` is applied (`KinectNoise`): axial noise,
disparity quantisation (depth steps z^2/315 m), range 0.4-4 m, grazing-angle dropout, flying
pixels at depth edges. Output is deterministic for a seed; camera poses depend on ``n_views``
only. Labels are -1 for invalid points and for flying pixels (valid points on no surface).

Valid point counts (measured, seed 0, 640 x 480 unless noted; all points = n_views x W x H)::

    n_views        1      2      3      4      6      8    5 @ 320x240
    obstacle    287k   432k   676k   936k  1488k  1995k    306k
    tunnel      199k   447k   637k   839k  1252k  1647k    261k
    staircase   232k   440k   690k   915k  1404k  1886k    294k
    kitchen     299k   515k   820k  1113k  1700k  2277k    353k

So ``make_scene("obstacle", n_views=6)`` gives ~1.5 M points and ``make_scene("obstacle",
n_views=5, width=320, height=240)`` ~300 k. With 2 or more views at 640 x 480 every part has
>= 200 occupied 1 cm voxels in some view (thin parts, listed in ``SyntheticScene.thin``:
>= 100 over all views; tested for 3 views); at 320 x 240 the kitchen mug falls to ~180.
Generation takes about 0.5-1.5 s for 3 views and 1.5-3 s for 6 views at 640 x 480 on the
shared 2-core machine (``examples/synthetic_scenes.py`` prints the figures).

Bare fused clouds: ``make_scene(name, bare=True)`` hands the same views over as a SLAM system
writes its map, one world-frame cloud of x y z only, without the ``view`` field or sensor
positions (``scene.camera_origins_known`` False), optionally voxel-fused (``fuse_voxel_m``);
``save_scene`` writes it as ``cloud.ply``. Extraction on it is compared with the same scene with
its sensor rays by ``bench/recovery.py --bare``.

Examples
--------
>>> from afford.geometry.synthetic import make_scene
>>> synth = make_scene("obstacle", n_views=1, width=64, height=48)
>>> synth.scene.n_points, synth.parts[:2]
(3072, ('floor', 'wall'))
"""

from ._generate import (
    SCENES,
    SyntheticFrame,
    SyntheticScene,
    SyntheticSceneError,
    make_scene,
    sense_depth,
)
from ._io import load_ground_truth, save_scene
from ._sensor import KINECT, NOISELESS, KinectNoise, intrinsics, look_at

__all__ = [
    "KINECT",
    "NOISELESS",
    "SCENES",
    "KinectNoise",
    "SyntheticFrame",
    "SyntheticScene",
    "SyntheticSceneError",
    "intrinsics",
    "load_ground_truth",
    "look_at",
    "make_scene",
    "save_scene",
    "sense_depth",
]

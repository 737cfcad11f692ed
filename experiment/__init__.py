"""afford.experiment: the paper's experiment (Sec. III-A, Fig. 8) end to end in MuJoCo.

A robot — two floating, mocap-driven hands with a force sensor at each wrist and a head depth
camera — faces an obstacle in its way (a pipe, a chair, a box, a box welded to the floor). It
perceives with the full pipeline, picks the most disturbing primitive that carries a Push or
Lift hypothesis, validates it by touch (afford.validation), executes the OAC (afford.engine.oac)
and perceives again, until the corridor is clear or nothing movable remains.
``docs/experiment.md`` describes the world, the loop and what is simplified.

Modules: :mod:`.world` (scenarios as MJCF, ``--fix``/``--mass``), :mod:`.hands` (mocap hands,
wrist force, force-limited moves, grasp welds), :mod:`.camera` (ray-cast depth with the Kinect
noise model, fused into a Scene), :mod:`.scene_objects` (obstacle clusters and candidates from
perception), :mod:`.placement` (base placements from the reachability map), :mod:`.loop` (the
loop), :mod:`.report` (report.json ``afford.experiment/1``, report.md, figures), :mod:`.run`
(``run_experiment``, what ``afford experiment`` calls).

Examples
--------
>>> from afford.experiment.run import run_experiment          # doctest: +SKIP
>>> result = run_experiment("fixed-box", out="experiment-out")  # doctest: +SKIP
>>> result.report["scenarios"][0]["steps"][0]["decision"]       # doctest: +SKIP
'refuted'
"""

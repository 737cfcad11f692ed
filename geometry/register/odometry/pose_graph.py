"""The pose graph (step 6): keyframes as nodes, odometry and loop edges, optimised by open3d's
``global_optimization`` (Levenberg-Marquardt with line-process pruning of bad loops)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from ._registration import _Frame, _reg
from .params import LoopClosure, OdometryParams
from .tracking import OdometryEdge


def _optimise(
    kf_ids: list[int],
    kf_pose: dict[int, npt.NDArray[np.float64]],
    odo_edges: list[OdometryEdge],
    loops: list[LoopClosure],
    frames: dict[int, _Frame],
    cfg: OdometryParams,
) -> dict[int, npt.NDArray[np.float64]]:
    """Pose graph over keyframes; open3d edges map source-node points into the target node."""
    node = {f: k for k, f in enumerate(kf_ids)}
    graph = _reg.PoseGraph()
    for f in kf_ids:
        graph.nodes.append(_reg.PoseGraphNode(kf_pose[f]))
    for kf, f, T_kf_f, info in odo_edges:  # source f, target kf
        graph.edges.append(_reg.PoseGraphEdge(node[f], node[kf], T_kf_f, info, uncertain=False))
    for lc in loops:
        info = _reg.get_information_matrix_from_point_clouds(
            frames[lc.b].fine, frames[lc.a].fine, cfg.fine_distance_m, lc.T_a_b
        )
        graph.edges.append(
            _reg.PoseGraphEdge(node[lc.b], node[lc.a], lc.T_a_b, info, uncertain=True)
        )
    option = _reg.GlobalOptimizationOption(
        max_correspondence_distance=cfg.fine_distance_m,
        edge_prune_threshold=0.25,
        preference_loop_closure=1.0,
        reference_node=0,
    )
    _reg.global_optimization(
        graph,
        _reg.GlobalOptimizationLevenbergMarquardt(),
        _reg.GlobalOptimizationConvergenceCriteria(),
        option,
    )
    return {f: np.asarray(graph.nodes[node[f]].pose).copy() for f in kf_ids}


def _optimised_poses(
    poses_odo: npt.NDArray[np.float64],
    rel_to_kf: dict[int, tuple[int, npt.NDArray[np.float64]]],
    kf_opt: dict[int, npt.NDArray[np.float64]],
) -> npt.NDArray[np.float64]:
    """Every tracked frame's pose after optimisation: its keyframe's optimised pose composed
    with its pose relative to that keyframe (skipped frames stay NaN)."""
    out = poses_odo.copy()
    for i, (kf, T_kf_f) in rel_to_kf.items():
        out[i] = kf_opt[kf] @ T_kf_f
    return out

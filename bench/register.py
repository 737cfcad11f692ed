"""Registration benchmark: odometry accuracy and speed on 7-Scenes, global registration on 3DMatch.

Inputs (read by path, never copied): ``../shared/scenes/sevenscenes_redkitchen`` (77 frames of
640x480 depth: consecutive 0-29 at 30 Hz and every 10th 0-490, ground-truth camera-to-world poses)
and ``../shared/scenes/geotransformer_3dmatch_pair`` (src/ref fragments, ``ref = T @ src``).

Prints one JSON object per line: wall time (s), CPU time (s), frames/s, peak RSS (MiB, process
high-water mark so far), and the accuracy figures (ATE RMSE after rigid alignment, RPE per frame
step; rotation / translation error of the 3DMatch transform).

    .venv/bin/python bench/register.py [--scenes ../shared/scenes] [--skip-rgbd]
        [--split all|tune|report|every_10th|consecutive_30hz] [--odometry-only]
        [--compare-previous]

Every-10th subsets: ``tune_every_10th`` (frames 0-240, 25 frames: what the defaults were tuned
on), ``report_every_10th`` (frames 250-490, the other 25: held out, never tuned on) and
``every_10th`` (all 50); ``consecutive_30hz`` is frames 0-29.

The machine is shared: wall times are noisy; CPU time is the steadier figure.
"""

from __future__ import annotations

import argparse
import json
import resource
import time
from pathlib import Path

import numpy as np


def _rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _emit(**kw) -> None:
    kw["peak_rss_mib"] = round(_rss_mib(), 1)
    print(
        json.dumps({k: (round(v, 5) if isinstance(v, float) else v) for k, v in kw.items()}),
        flush=True,
    )


def _kitchen(scenes: Path):
    from afford.geometry.io.rgbd import find_frames

    frames = find_frames(scenes / "sevenscenes_redkitchen")
    numbers = [int(p.name.split("-")[1].split(".")[0]) for p in frames.depth_paths]
    every_10th = [k for k, i in enumerate(numbers) if i % 10 == 0]
    subsets = {
        "consecutive_30hz": [k for k, i in enumerate(numbers) if i < 30],
        "tune_every_10th": [k for k in every_10th if numbers[k] <= 240],
        "report_every_10th": [k for k in every_10th if numbers[k] >= 250],
        "every_10th": every_10th,
    }
    return frames, subsets


#: the tracking before issue 14 (frame-to-frame / keyframe ICP, 2 levels, no kernel), for
#: ``--compare-previous``: the same machine load for both
PREVIOUS_DEFAULTS = {
    "icp_levels": 2,
    "coarse_distance_m": 0.15,
    "icp_kernel": "none",
    "local_map_keyframes": 0,
}

#: --split name -> the subsets it runs
SPLITS = {
    "all": ("consecutive_30hz", "tune_every_10th", "report_every_10th", "every_10th"),
    "tune": ("tune_every_10th",),
    "report": ("report_every_10th",),
    "every_10th": ("every_10th",),
    "consecutive_30hz": ("consecutive_30hz",),
}


def bench_odometry(
    scenes: Path, *, methods: tuple[str, ...], split: tuple[str, ...] = SPLITS["all"]
) -> None:
    from afford.geometry.io.rgbd import read_color, read_depth
    from afford.geometry.register import (
        OdometryParams,
        absolute_trajectory_error,
        relative_pose_error,
        rgbd_odometry,
    )

    frames, subsets = _kitchen(scenes)

    def read(k):
        return read_depth(
            frames.depth_paths[k], depth_scale_m=frames.depth_scale_m,
            invalid_values=frames.invalid_values,
        )  # fmt: skip

    for subset in split:
        sel = subsets[subset]
        gt = frames.poses[sel]
        for method in methods:
            if method.startswith("rgbd") and subset != "consecutive_30hz":
                continue
            colors = None
            if method == "rgbd_color":  # 7-Scenes colour is NOT registered to depth: measured
                colors = [read_color(frames.color_paths[k]) for k in sel]
            # timed from the PNG files: reading + odometry + loop closures + pose graph
            t0, c0 = time.perf_counter(), time.process_time()
            params = (
                PREVIOUS_DEFAULTS if method == "icp_previous" else {"method": method.split("_")[0]}
            )
            res = rgbd_odometry(
                (read(k) for k in sel),
                frames.intrinsics,
                config=OdometryParams(**params),
                colors=colors,
            )
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            ate = absolute_trajectory_error(res.poses, gt)
            ate_odo = absolute_trajectory_error(res.poses_odometry, gt)
            rpe = relative_pose_error(res.poses, gt)
            _emit(
                bench="odometry",
                subset=subset,
                method=method,
                frames=len(sel),
                image="640x480",
                wall_s=wall,
                cpu_s=cpu,
                frames_per_s=len(sel) / wall,
                frames_per_cpu_s=len(sel) / cpu,
                tracking_s=res.wall_s["tracking"],
                loops_s=res.wall_s["loops"],
                optimisation_s=res.wall_s["optimisation"],
                skipped=res.n_skipped,
                keyframes=len(res.keyframes),
                loop_closures=len(res.loop_closures),
                ate_rmse_m=ate.rmse_m,
                ate_max_m=ate.max_m,
                ate_rmse_m_before_pose_graph=ate_odo.rmse_m,
                rpe_trans_rmse_m=rpe.trans_rmse_m,
                rpe_rot_rmse_deg=rpe.rot_rmse_deg,
                target_ate_rmse_m=0.05 if subset == "consecutive_30hz" else 0.08,
                target_frames_per_s=10.0 if subset == "consecutive_30hz" else None,
                tuned_on=subset == "tune_every_10th" or subset == "consecutive_30hz",
            )


def bench_fusion(scenes: Path) -> None:
    from afford.geometry.io.rgbd import read_depth
    from afford.geometry.register import fuse_tsdf, fuse_voxels

    frames, subsets = _kitchen(scenes)
    sel = subsets["consecutive_30hz"]
    for name, fn in (("voxel", fuse_voxels), ("tsdf", fuse_tsdf)):
        t0, c0 = time.perf_counter(), time.process_time()
        depths = (
            read_depth(frames.depth_paths[k], depth_scale_m=frames.depth_scale_m,
                       invalid_values=frames.invalid_values)
            for k in sel
        )  # fmt: skip
        scene = fn(depths, frames.poses[sel], frames.intrinsics, voxel_m=0.01)
        _emit(
            bench="fusion",
            method=name,
            frames=len(sel),
            voxel_m=0.01,
            wall_s=time.perf_counter() - t0,
            cpu_s=time.process_time() - c0,
            points=scene.n_points,
        )


def bench_global(scenes: Path) -> None:
    from afford.geometry.register import global_register, rotation_angle_deg

    d = scenes / "geotransformer_3dmatch_pair"
    src, ref, gt = np.load(d / "src.npy"), np.load(d / "ref.npy"), np.load(d / "gt.npy")
    for voxel in (0.05, 0.035):
        for seed in (0, 1, 2):
            t0, c0 = time.perf_counter(), time.process_time()
            r = global_register(src, ref, voxel_m=voxel, seed=seed)
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            E = np.linalg.inv(gt) @ r.T
            _emit(
                bench="global_registration",
                pair="geotransformer_3dmatch_pair",
                voxel_m=voxel,
                seed=seed,
                wall_s=wall,
                cpu_s=cpu,
                rotation_error_deg=float(rotation_angle_deg(E[:3, :3])),
                translation_error_m=float(np.linalg.norm(E[:3, 3])),
                fitness=r.fitness,
                inlier_rmse_m=r.inlier_rmse_m,
                target="rotation < 5 deg, translation < 0.10 m",
            )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--scenes", type=Path, default=Path(__file__).resolve().parents[2] / "shared" / "scenes"
    )
    ap.add_argument("--skip-rgbd", action="store_true", help="skip open3d's RGB-D odometry (slow)")
    ap.add_argument(
        "--split", choices=sorted(SPLITS), default="all",
        help="odometry subsets: tune (frames 0-240 every 10th), report (250-490, held out), "
        "every_10th (all 50), consecutive_30hz (0-29), all (default: each of them)",
    )  # fmt: skip
    ap.add_argument(
        "--compare-previous", action="store_true",
        help="also run the tracking before issue 14 (frame-to-frame ICP) on each subset",
    )  # fmt: skip
    ap.add_argument(
        "--odometry-only", action="store_true", help="skip the fusion and 3DMatch benchmarks"
    )
    args = ap.parse_args()
    if not (args.scenes / "sevenscenes_redkitchen").is_dir():
        raise SystemExit(f"scenes not found at {args.scenes}")
    bench_odometry(
        args.scenes,
        methods=("icp",)
        + (("icp_previous",) if args.compare_previous else ())
        + (() if args.skip_rgbd else ("rgbd", "rgbd_color")),
        split=SPLITS[args.split],
    )
    if not args.odometry_only:
        bench_fusion(args.scenes)
        bench_global(args.scenes)


if __name__ == "__main__":
    main()

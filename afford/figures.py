"""Paper-style figures of an extraction (Kaiser et al. 2015, Fig. 3b segments, Fig. 3c primitives).

Points are drawn as a z-buffered orthographic splat (numpy, vectorised) from three views built on
the scene's up direction (top, front as seen from the cameras, oblique), then laid out and labelled
with matplotlib's headless Agg backend. Clouds are subsampled to ``max_points`` (150 k) so a figure
of a 1.5 M-point scene takes about a second.
"""

from __future__ import annotations

import os
from collections import Counter
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
from afford.errors import AffordError

if TYPE_CHECKING:
    from afford.geometry.scene import Scene

__all__ = [
    "palette",
    "render_views",
    "save_base_pose_figure",
    "save_primitive_figure",
    "save_segment_figure",
]

GREY = np.array([0.84, 0.84, 0.84])
"""Colour of unassigned points."""

_BASE = np.array(
    [
        [0.122, 0.467, 0.706],
        [1.000, 0.498, 0.055],
        [0.173, 0.627, 0.173],
        [0.839, 0.153, 0.157],
        [0.580, 0.404, 0.741],
        [0.549, 0.337, 0.294],
        [0.890, 0.467, 0.761],
        [0.737, 0.741, 0.133],
        [0.090, 0.745, 0.812],
        [0.682, 0.780, 0.910],
        [1.000, 0.733, 0.471],
        [0.596, 0.875, 0.541],
        [1.000, 0.596, 0.588],
        [0.773, 0.690, 0.835],
        [0.769, 0.612, 0.580],
        [0.969, 0.714, 0.824],
        [0.859, 0.859, 0.553],
        [0.620, 0.855, 0.898],
        [0.400, 0.400, 0.000],
        [0.000, 0.400, 0.400],
    ]
)


def palette(n: int) -> npt.NDArray[np.float64]:
    """``n`` distinct RGB colours in [0, 1]: 20 hand-picked ones, then golden-ratio hues."""
    if n <= len(_BASE):
        return _BASE[:n].copy()
    import matplotlib.colors as mcolors

    k = np.arange(n - len(_BASE))
    hsv = np.stack(
        [(0.13 + k * 0.618034) % 1.0, 0.55 + 0.35 * ((k // 7) % 2), 0.95 - 0.25 * ((k // 3) % 2)],
        axis=1,
    )
    return np.vstack([_BASE, mcolors.hsv_to_rgb(hsv)])


def _frame(scene: Scene, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World -> (right, forward, up) axes: up from the scene, forward from the cameras' view."""
    up = np.asarray(scene.up, dtype=float)
    up = up / np.linalg.norm(up)
    centre = np.median(pts, axis=0)
    cams = np.asarray(getattr(scene, "camera_origins", np.zeros((1, 3))), dtype=float).reshape(
        -1, 3
    )
    fwd = centre - cams.mean(axis=0)
    fwd = fwd - (fwd @ up) * up
    if np.linalg.norm(fwd) < 1e-6:  # camera above the centre: use the main horizontal direction
        flat = pts - centre
        flat = flat - np.outer(flat @ up, up)
        _, _, vt = np.linalg.svd(flat[:: max(1, len(flat) // 20000)], full_matrices=False)
        fwd = vt[1] if abs(vt[0] @ up) > 0.9 else vt[0]
        fwd = fwd - (fwd @ up) * up
    fwd = fwd / np.linalg.norm(fwd)
    right = np.cross(fwd, up)
    return right, fwd, up


def _views(scene: Scene, pts: np.ndarray) -> list[tuple[str, np.ndarray]]:
    """Top, front and oblique views: 3x3 matrices with rows (image x, image y, towards viewer)."""
    right, fwd, up = _frame(scene, pts)

    def rot(vec: np.ndarray, axis: np.ndarray, ang: float) -> np.ndarray:
        return (
            vec * np.cos(ang)
            + np.cross(axis, vec) * np.sin(ang)
            + axis * (axis @ vec) * (1 - np.cos(ang))
        )

    az, el = np.radians(35.0), np.radians(30.0)
    view_dir = rot(fwd, up, az)  # direction the oblique viewer looks along (horizontal part)
    view_dir = np.cos(el) * view_dir - np.sin(el) * up
    o_right = np.cross(view_dir, up)
    o_right /= np.linalg.norm(o_right)
    o_up = np.cross(o_right, view_dir)
    return [
        ("top", np.stack([right, fwd, up])),
        ("front", np.stack([right, up, -fwd])),
        ("oblique", np.stack([o_right, o_up, -view_dir])),
    ]


def _splat(
    xy: np.ndarray,
    depth: np.ndarray,
    rgb: np.ndarray,
    *,
    width: int,
    height: int,
    radius: int,
    marks: np.ndarray | None = None,
) -> np.ndarray:
    """Z-buffered orthographic rendering of coloured points into an RGBA image, white ground.

    ``marks`` ((M, 2), same projection) are drawn on top as black dots (grasp points, Fig. 3c).
    """
    lo = np.percentile(xy, 0.2, axis=0)
    hi = np.percentile(xy, 99.8, axis=0)
    span = np.maximum(hi - lo, 1e-6)
    pad = 0.04 * span
    lo, span = lo - pad, span + 2 * pad
    scale = min((width - 1) / span[0], (height - 1) / span[1])
    off = np.array([(width - 1) - span[0] * scale, (height - 1) - span[1] * scale]) / 2
    px = np.round((xy[:, 0] - lo[0]) * scale + off[0]).astype(np.int64)
    py = np.round((height - 1) - ((xy[:, 1] - lo[1]) * scale + off[1])).astype(np.int64)
    # depth shading: far points darker, nearer brighter
    d = (depth - depth.min()) / max(float(np.ptp(depth)), 1e-9)
    shade = (0.62 + 0.38 * d)[:, None]
    col = np.clip(rgb * shade, 0, 1)
    offs = np.arange(-radius, radius + 1)
    dx, dy = np.meshgrid(offs, offs)
    keep = dx**2 + dy**2 <= radius**2 + radius
    dx, dy = dx[keep], dy[keep]
    ax = (px[:, None] + dx[None, :]).ravel()
    ay = (py[:, None] + dy[None, :]).ravel()
    idx = np.repeat(np.arange(len(px)), len(dx))
    inside = (ax >= 0) & (ax < width) & (ay >= 0) & (ay < height)
    ax, ay, idx = ax[inside], ay[inside], idx[inside]
    flat = ay * width + ax
    dep = depth[idx]
    zbuf = np.full(height * width, -np.inf)
    np.maximum.at(zbuf, flat, dep)  # per pixel, the nearest point (largest depth value) wins
    win = dep >= zbuf[flat]
    img = np.ones((height * width, 4))
    img[flat[win], :3] = col[idx[win]]
    if marks is not None and len(marks):
        mx = np.round((marks[:, 0] - lo[0]) * scale + off[0]).astype(np.int64)
        my = np.round((height - 1) - ((marks[:, 1] - lo[1]) * scale + off[1])).astype(np.int64)
        r = radius + 2
        o = np.arange(-r, r + 1)
        ddx, ddy = np.meshgrid(o, o)
        disc = ddx**2 + ddy**2 <= r**2
        bx = (mx[:, None] + ddx[disc][None, :]).ravel()
        by = (my[:, None] + ddy[disc][None, :]).ravel()
        ok = (bx >= 0) & (bx < width) & (by >= 0) & (by < height)
        img[by[ok] * width + bx[ok], :3] = 0.0
    return img.reshape(height, width, 4)


def render_views(
    scene: Scene,
    rgb: np.ndarray,
    *,
    max_points: int = 150_000,
    width: int = 640,
    height: int = 480,
    seed: int = 0,
    point_index: np.ndarray | None = None,
    markers: np.ndarray | None = None,
) -> list[tuple[str, np.ndarray]]:
    """Render the valid points of ``scene`` in ``rgb`` ((N, 3) in [0, 1]) from three views.

    Returns ``[(name, (height, width, 4) float image), ...]`` for the top, front and oblique views.
    ``point_index`` restricts the drawing to those input indices (before subsampling);
    ``markers`` ((M, 3), world frame) are drawn on top as black dots.
    """
    pts_all = np.asarray(scene.points, dtype=float)
    idx = np.flatnonzero(np.asarray(scene.valid, dtype=bool) & np.isfinite(pts_all).all(axis=1))
    if point_index is not None:
        idx = np.intersect1d(idx, point_index)
    if idx.size == 0:
        raise AffordError("nothing to draw: the scene has no valid points")
    if idx.size > max_points:
        idx = np.sort(np.random.default_rng(seed).choice(idx, size=max_points, replace=False))
    pts = pts_all[idx]
    col = np.asarray(rgb, dtype=float)[idx]
    radius = 1 if idx.size > 40_000 else 2
    out = []
    for name, basis in _views(scene, pts):
        centre = pts.mean(axis=0)
        proj = (pts - centre) @ basis.T
        marks = None if markers is None else ((np.asarray(markers) - centre) @ basis.T)[:, :2]
        img = _splat(
            proj[:, :2], proj[:, 2], col, width=width, height=height, radius=radius, marks=marks
        )
        out.append((name, img))
    return out


def _figure(
    panels: list[tuple[str, np.ndarray]],
    path: str | os.PathLike[str],
    *,
    title: str | None,
    handles: list[Any],
    dpi: int = 110,
) -> None:
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    fig = Figure(
        figsize=(3 * panels[0][1].shape[1] / dpi, panels[0][1].shape[0] / dpi + 1.1), dpi=dpi
    )
    axes = fig.subplots(1, len(panels))
    for ax, (name, img) in zip(np.atleast_1d(axes), panels, strict=True):
        ax.imshow(img, interpolation="nearest")
        ax.set_title(name, fontsize=10)
        ax.set_xticks([])
        ax.set_yticks([])
        for spine in ax.spines.values():
            spine.set_color("0.8")
    if title:
        fig.suptitle(title, fontsize=11)
    if handles:
        fig.legend(
            handles=handles,
            loc="lower center",
            ncol=min(len(handles), 6),
            fontsize=9,
            frameon=False,
        )
    fig.subplots_adjust(
        left=0.01, right=0.99, top=0.86 if title else 0.92, bottom=0.12, wspace=0.03
    )
    fig.savefig(os.fspath(path), format="png")


def _check_labels(scene: Scene, labels: npt.ArrayLike, what: str) -> np.ndarray:
    arr = np.asarray(labels)
    if arr.shape != (scene.n_points,):
        raise AffordError(
            f"{what}: expected one entry per input point ({scene.n_points}), got shape {arr.shape}"
        )
    return arr.astype(np.int64, copy=False)


def save_primitive_figure(
    scene: Scene,
    labels: npt.ArrayLike,
    primitives: Sequence[Any],
    path: str | os.PathLike[str],
    *,
    title: str | None = None,
    max_points: int = 150_000,
    grasp_points: np.ndarray | None = None,
) -> None:
    """Write a Fig. 3c-style PNG: points coloured by primitive, unassigned points light grey.

    ``grasp_points`` ((M, 3) positions, world frame) are drawn as black dots, as in the paper.

    Parameters
    ----------
    scene : Scene
        The scene the labels refer to.
    labels : (N,) int array
        Primitive id per input point (file order), -1 for none.
    primitives : sequence of Plane / Cylinder / Sphere
        The primitives (``id`` and ``type`` are used for colours and the legend).
    path : path
        Output PNG file; its folder must exist.
    title : str, optional
        Figure title; by default the input file name and the primitive counts.
    max_points : int
        Subsample to at most this many points for speed.
    """
    from matplotlib.lines import Line2D

    lab = _check_labels(scene, labels, "labels")
    ids = [int(p.id) for p in primitives]
    n_col = max([*ids, int(lab.max(initial=-1))], default=-1) + 1
    colors = palette(max(n_col, 1))
    rgb = np.tile(GREY, (scene.n_points, 1))
    has = lab >= 0
    rgb[has] = colors[lab[has] % len(colors)]
    marks = None if grasp_points is None else np.asarray(grasp_points, float).reshape(-1, 3)
    panels = render_views(scene, rgb, max_points=max_points, markers=marks)
    counts = Counter(str(p.type) for p in primitives)
    valid = np.asarray(scene.valid, dtype=bool)
    frac_unassigned = float((~has & valid).sum()) / max(int(valid.sum()), 1)
    handles = []
    for kind in ("plane", "cylinder", "sphere"):
        if counts.get(kind):
            first = next(p for p in primitives if p.type == kind)
            plural = "" if counts[kind] == 1 else "s"
            handles.append(
                Line2D(
                    [],
                    [],
                    ls="",
                    marker="s",
                    ms=9,
                    color=colors[int(first.id) % len(colors)],
                    label=f"{counts[kind]} {kind}{plural}",
                )
            )
    handles.append(
        Line2D(
            [],
            [],
            ls="",
            marker="s",
            ms=9,
            color=GREY,
            label=f"unassigned ({100 * frac_unassigned:.0f} %)",
        )
    )
    if marks is not None and len(marks):
        handles.append(
            Line2D([], [], ls="", marker="o", ms=6, color="k", label=f"{len(marks)} grasp points")
        )
    if title is None:
        name = os.path.basename(str(scene.source.get("path", "") or "")) or "scene"
        title = f"{name}: {len(primitives)} primitives"
    _figure(panels, path, title=title, handles=handles)


def save_base_pose_figure(
    path: str | os.PathLike[str],
    base_poses: Any,
    grasp_positions: npt.ArrayLike,
    *,
    floor_m: float = 0.0,
    top: int | None = 1500,
    title: str | None = None,
) -> None:
    """Write a Fig. 7-style PNG: robot placements as fans on the floor, the grasp as a red ball.

    Each floor cell of :class:`afford.geometry.robot.BasePoses` (the best ``top`` cells) is a fan
    pointing along its best heading, coloured by score (hotter = better); the grasp points are
    red balls with a drop line to the floor.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib import colormaps
    from matplotlib.figure import Figure
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    g = np.asarray(grasp_positions, float).reshape(-1, 3)
    fig = Figure(figsize=(7.0, 5.6), dpi=110)
    ax = fig.add_subplot(projection="3d")
    cmap = colormaps["YlOrRd"]
    # one fan per floor cell: its best heading (poses come best first)
    xy = np.column_stack([base_poses.x_m, base_poses.y_m]) if len(base_poses) else np.zeros((0, 2))
    _, first = np.unique(np.round(xy / max(base_poses.cell_m, 1e-9)), axis=0, return_index=True)
    first = np.sort(first)[: top if top is not None else None]
    if len(first):
        x, y = base_poses.x_m[first], base_poses.y_m[first]
        yaw, score = base_poses.yaw_rad[first], base_poses.score[first]
        r = 1.2 * base_poses.cell_m
        half = max(0.5 * base_poses.yaw_step_rad, np.radians(15.0))
        arc = np.linspace(-half, half, 7)
        fans = []
        for xi, yi, a in zip(x, y, yaw, strict=True):
            rim = np.column_stack(
                [xi + r * np.cos(a + arc), yi + r * np.sin(a + arc), np.full(len(arc), floor_m)]
            )
            fans.append(np.vstack([[xi, yi, floor_m], rim]))
        s = score / max(float(score.max()), 1e-12)
        order = np.argsort(s)  # the best drawn last, on top
        coll = Poly3DCollection(
            [fans[i] for i in order], facecolors=cmap(0.15 + 0.85 * s[order]), edgecolors="none"
        )
        ax.add_collection3d(coll)
        pts = np.vstack([np.column_stack([x, y]), g[:, :2]])
    else:
        pts = g[:, :2]
    ax.scatter(g[:, 0], g[:, 1], g[:, 2], s=120, c="red", depthshade=False, label="grasp")
    for p in g:
        ax.plot([p[0], p[0]], [p[1], p[1]], [floor_m, p[2]], color="red", lw=0.8)
    lo, hi = pts.min(axis=0) - 0.3, pts.max(axis=0) + 0.3
    span = float(max(hi - lo))
    mid = (lo + hi) / 2
    ax.set_xlim(mid[0] - span / 2, mid[0] + span / 2)
    ax.set_ylim(mid[1] - span / 2, mid[1] + span / 2)
    ax.set_zlim(floor_m, floor_m + max(span / 2, float(g[:, 2].max() - floor_m) + 0.2))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.view_init(elev=35, azim=-60)
    ax.set_title(title or f"robot placements: {len(base_poses)} floor poses reach", fontsize=10)
    fig.savefig(os.fspath(path), format="png")


def save_segment_figure(
    scene: Scene,
    segments: npt.ArrayLike,
    path: str | os.PathLike[str],
    *,
    title: str | None = None,
    max_points: int = 150_000,
) -> None:
    """Write a Fig. 3b-style PNG: points coloured by segment (-1 light grey)."""
    from matplotlib.lines import Line2D

    seg = _check_labels(scene, segments, "segments")
    n = int(seg.max(initial=-1)) + 1
    colors = palette(max(n, 1))
    if n > len(_BASE):  # shuffle so that neighbouring segment ids differ visibly
        colors = colors[np.random.default_rng(1).permutation(n)]
    rgb = np.tile(GREY, (scene.n_points, 1))
    has = seg >= 0
    rgb[has] = colors[seg[has]]
    panels = render_views(scene, rgb, max_points=max_points)
    handles = [
        Line2D(
            [], [], ls="", marker="s", ms=9, color=colors[0] if n else GREY, label=f"{n} segments"
        ),
        Line2D([], [], ls="", marker="s", ms=9, color=GREY, label="no segment"),
    ]
    if title is None:
        name = os.path.basename(str(scene.source.get("path", "") or "")) or "scene"
        title = f"{name}: {n} segments"
    _figure(panels, path, title=title, handles=handles)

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

__all__ = ["palette", "render_views", "save_primitive_figure", "save_segment_figure"]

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
    xy: np.ndarray, depth: np.ndarray, rgb: np.ndarray, *, width: int, height: int, radius: int
) -> np.ndarray:
    """Z-buffered orthographic rendering of coloured points into an RGBA image, white ground."""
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
) -> list[tuple[str, np.ndarray]]:
    """Render the valid points of ``scene`` in ``rgb`` ((N, 3) in [0, 1]) from three views.

    Returns ``[(name, (height, width, 4) float image), ...]`` for the top, front and oblique views.
    ``point_index`` restricts the drawing to those input indices (before subsampling).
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
        proj = (pts - pts.mean(axis=0)) @ basis.T
        out.append(
            (name, _splat(proj[:, :2], proj[:, 2], col, width=width, height=height, radius=radius))
        )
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
) -> None:
    """Write a Fig. 3c-style PNG: points coloured by primitive, unassigned points light grey.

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
    panels = render_views(scene, rgb, max_points=max_points)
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
    if title is None:
        name = os.path.basename(str(scene.source.get("path", "") or "")) or "scene"
        title = f"{name}: {len(primitives)} primitives"
    _figure(panels, path, title=title, handles=handles)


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

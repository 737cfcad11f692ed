"""The compiled loops of the grid path's region growing and pixel refinement
(`_grow_kernels`, `_refine_kernels`) give exactly what the numpy / Python definitions below
give (the loops they replaced, issue 14), on a generated depth frame."""

from __future__ import annotations

import numpy as np
import pytest
from afford.geometry.fit import ransac
from afford.geometry.noise import NOISE_MODELS
from afford.geometry.organised import GridParams, grid_shape
from afford.geometry.organised.cells import cell_planes, plane_of_moments
from afford.geometry.organised.grow import grow_planes, grow_smooth
from afford.geometry.organised.refine import assign_pixels, dilate_cells, pixel_normals

synthetic = pytest.importorskip("afford.geometry.synthetic")


@pytest.fixture(scope="module")
def frame():
    scene = synthetic.make_scene("kitchen", n_views=1, seed=0).scene
    h, w = grid_shape(scene)
    origin = np.asarray(scene.camera_origins, dtype=np.float64).reshape(3)
    noise = NOISE_MODELS["kinect"]
    g = GridParams()
    cells = cell_planes(
        scene.points,
        scene.valid,
        (h, w),
        origin,
        noise,
        cell_px=g.cell_px,
        min_valid_fraction=g.min_valid_fraction,
        planar_sigmas=g.planar_sigmas,
    )
    return scene, (h, w), origin, noise, cells


def _neighbours(c, hc, wc):
    i, j = divmod(c, wc)
    return [x for x, ok in (((i - 1) * wc + j, i > 0), ((i + 1) * wc + j, i < hc - 1),
                            (c - 1, j > 0), (c + 1, j < wc - 1)) if ok]  # fmt: skip


def _grow_planes_python(cells, noise, origin, angle, eps_sigmas):
    """The Python fill `grow_planes` compiled: seeds by residual, refit when a region doubles."""
    hc, wc = cells.shape
    cos_t = np.cos(np.deg2rad(angle))
    eps = (eps_sigmas * noise.sigma(cells.range_m)).tolist()
    normal, mean, free = cells.normal.tolist(), cells.mean.tolist(), cells.planar.tolist()
    label = [-1] * len(free)
    order = np.flatnonzero(cells.planar)
    order = order[np.argsort(cells.rms[order] / noise.sigma(cells.range_m[order]))]
    region = 0
    for seed in order.tolist():
        if label[seed] >= 0:
            continue
        label[seed], members, queue, refit_at = region, [seed], [seed], 2
        n, m = normal[seed], mean[seed]
        while queue:
            for nb in _neighbours(queue.pop(), hc, wc):
                if not free[nb] or label[nb] >= 0:
                    continue
                a, b = normal[nb], mean[nb]
                if abs(a[0] * n[0] + a[1] * n[1] + a[2] * n[2]) < cos_t:
                    continue
                if (
                    abs((b[0] - m[0]) * n[0] + (b[1] - m[1]) * n[1] + (b[2] - m[2]) * n[2])
                    > eps[nb]
                ):
                    continue
                label[nb] = region
                members.append(nb)
                queue.append(nb)
                if len(members) >= refit_at:
                    refit_at *= 2
                    k = np.asarray(members)
                    mu, nn, _ = plane_of_moments(cells.count[k].sum(keepdims=True),
                                                 cells.sum[k].sum(axis=0)[None],
                                                 cells.outer[k].sum(axis=0)[None])  # fmt: skip
                    m, n = (mu[0] + origin).tolist(), nn[0].tolist()
        region += 1
    return np.asarray(label)


def _grow_smooth_python(cells, candidates, noise, angle, eps_sigmas):
    hc, wc = cells.shape
    cos_t = np.cos(np.deg2rad(angle))
    eps = (eps_sigmas * noise.sigma(cells.range_m)).tolist()
    normal, mean, free = cells.normal.tolist(), cells.mean.tolist(), candidates.tolist()
    label, region = [-1] * len(free), 0
    for seed in np.flatnonzero(candidates).tolist():
        if label[seed] >= 0:
            continue
        label[seed], queue = region, [seed]
        while queue:
            c = queue.pop()
            n, m = normal[c], mean[c]
            for nb in _neighbours(c, hc, wc):
                if not free[nb] or label[nb] >= 0:
                    continue
                a, b = normal[nb], mean[nb]
                if abs(a[0] * n[0] + a[1] * n[1] + a[2] * n[2]) < cos_t:
                    continue
                gap = (b[0] - m[0]) * n[0] + (b[1] - m[1]) * n[1] + (b[2] - m[2]) * n[2]
                if abs(gap) > eps[nb] + eps[c]:
                    continue
                label[nb] = region
                queue.append(nb)
        region += 1
    return np.asarray(label)


@pytest.mark.parametrize("angle", [5.0, 12.0, 30.0])
def test_compiled_plane_growth_is_the_python_fill(frame, angle):
    _, _, origin, noise, cells = frame
    got = grow_planes(cells, noise, origin, plane_angle_deg=angle, plane_eps_sigmas=3.0)
    want = _grow_planes_python(cells, noise, origin, angle, 3.0)
    assert got.max() >= 3  # several regions, some grown past a refit
    assert np.bincount(got[got >= 0]).max() >= 8
    np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("angle", [3.0, 10.0, 25.0])
def test_compiled_smooth_growth_is_the_python_fill(frame, angle):
    _, _, _, noise, cells = frame
    cand = cells.count > 0
    got = grow_smooth(cells, cand, noise, smooth_angle_deg=angle, eps_sigmas=3.0)
    np.testing.assert_array_equal(got, _grow_smooth_python(cells, cand, noise, angle, 3.0))
    assert got.max() >= 1


def _pixel_normals_numpy(points, shape, step_px, steps, valid):
    h, w = shape
    out = np.full((h * w, 3), np.nan)
    at = np.flatnonzero(valid)
    pick = np.searchsorted(np.asarray(steps), np.minimum(step_px[at], steps[-1]))
    for k, s in enumerate(steps):
        rows = at[pick == k]
        i, j = np.divmod(rows, w)
        rows = rows[(i >= s) & (i < h - s) & (j >= s) & (j < w - s)]
        du = points[rows + s] - points[rows - s]
        dv = points[rows + s * w] - points[rows - s * w]
        n = np.cross(du, dv)
        with np.errstate(invalid="ignore", divide="ignore"):
            out[rows] = n / np.linalg.norm(n, axis=1, keepdims=True)
    return out


def test_compiled_pixel_normals_are_numpys_bit_for_bit(frame):
    scene, shape, *_ = frame
    rng = np.random.default_rng(1)
    step_px = rng.uniform(0.5, 20.0, scene.n_points)
    step_px[rng.random(scene.n_points) < 0.01] = np.nan  # no step: no normal
    got = pixel_normals(scene.points, shape, step_px, valid=scene.valid)
    want = _pixel_normals_numpy(scene.points, shape, step_px, (2, 4, 8, 16), scene.valid)
    assert np.isfinite(got).all(axis=1).sum() > 0.5 * scene.n_valid
    np.testing.assert_array_equal(got, want)  # NaN where numpy's is NaN


def _assign_numpy(points, valid, eps_m, cell_pixels, cell_shape, surfaces, normals, cos_min):
    label = np.full(len(valid), -1)
    best = np.full(len(valid), 1.0)
    for k, (shape, params, cmask) in enumerate(surfaces):
        pix = cell_pixels[dilate_cells(cmask, cell_shape, 1)].ravel()
        pix = pix[valid[pix]]
        d = ransac.distance(shape, params, points[pix]) / eps_m[pix]
        if normals is not None:
            if shape == "plane":
                u = np.broadcast_to(np.asarray(params["normal"]), (len(pix), 3))
            else:
                r = points[pix] - params["axis_point"]
                u = r - np.outer(r @ params["axis"], params["axis"])
                u /= np.maximum(np.linalg.norm(u, axis=1, keepdims=True), 1e-12)
            c = np.abs(np.einsum("ij,ij->i", normals[pix], u))
            d[c < cos_min[pix]] = np.inf
        better = d <= best[pix]
        best[pix[better]] = d[better]
        label[pix[better]] = k
    return label


@pytest.mark.parametrize("with_normals", [False, True])
def test_compiled_pixel_assignment_is_the_numpy_loop(frame, with_normals):
    scene, shape, origin, noise, cells = frame
    region = grow_planes(cells, noise, origin, plane_angle_deg=12.0, plane_eps_sigmas=3.0)
    surfaces = []
    for r in np.flatnonzero(np.bincount(region[region >= 0]) >= 4)[:12].tolist():
        m = region == r
        mu, nn, _ = plane_of_moments(cells.count[m].sum(keepdims=True),
                                     cells.sum[m].sum(axis=0)[None],
                                     cells.outer[m].sum(axis=0)[None])  # fmt: skip
        surfaces.append(("plane", {"normal": nn[0], "offset": float(-nn[0] @ (mu[0] + origin))}, m))
    m = region == region.max()  # a cylinder through one region's cells (numpy's path)
    centre = cells.mean[m].mean(axis=0)
    surfaces.append(("cylinder", {"axis": np.array([0.0, 1.0, 0.0]),
                                  "axis_point": centre + np.array([0.0, 0.0, 0.3]),
                                  "radius": 0.3}, m))  # fmt: skip
    valid = scene.valid
    rng = np.random.default_rng(2)
    eps = np.where(valid, rng.uniform(0.005, 0.03, len(valid)), np.inf)
    normals = cos_min = None
    if with_normals:
        step = np.full(len(valid), 4.0)
        normals = pixel_normals(scene.points, shape, step, valid=valid)
        cos_min = np.full(len(valid), np.cos(np.deg2rad(20.0)))
    got = assign_pixels(scene.points, valid, eps, cells.pixels, cells.shape, surfaces,
                        normals=normals, cos_min=cos_min)  # fmt: skip
    want = _assign_numpy(scene.points, valid, eps, cells.pixels, cells.shape, surfaces, normals,
                         cos_min)  # fmt: skip
    assert (got >= 0).sum() > 0.3 * scene.n_valid
    assert len(np.unique(got[got >= 0])) >= 5
    np.testing.assert_array_equal(got, want)


def test_members_are_those_of_a_stable_argsort():
    from afford.geometry.organised.refine import members_of

    rng = np.random.default_rng(9)
    for trial in range(200):
        n = int(rng.integers(0, 60))
        label = rng.integers(-3, n + 3, int(rng.integers(0, 4000)))
        label = label.astype(np.int32 if trial % 2 else np.int64)
        order = np.argsort(label, kind="stable")
        bounds = np.searchsorted(label[order], np.arange(n + 1))
        got = members_of(label, n)
        assert len(got) == n
        for k in range(n):
            assert np.array_equal(got[k], order[bounds[k] : bounds[k + 1]]), (trial, k)

"""Free-standing vs attached from contacts (afford.geometry.attachment).

Hand-built arrangements (sampled surfaces with 3 mm noise, models with their true
parameters) check each rule; the generated scenes check the agreement with the ground truth on
ground-truth primitives (all scenes) and on extracted ones (obstacle, kitchen; seed 0). The
fast paths (parts from grid links, contacts from box picks, label lookup) are checked against
the plain computations (Euclidean clusters, contacts between whole primitives).
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from afford.geometry.attachment import (
    AttachmentInputError,
    AttachmentParams,
    attachment,
    free_standing,
)
from afford.geometry.primitives import Cylinder, Plane, Sphere

Z = np.array([0.0, 0.0, 1.0])
RNG = np.random.default_rng(7)
SPACING_M = 0.007
NOISE_M = 0.003


def _noisy(p):
    return p + RNG.normal(0.0, NOISE_M, p.shape)


def rect(centre, normal, u, width_m, height_m):
    """Points on a rectangle (``u`` along ``width_m``) and its Plane model (id set later)."""
    c, n, u = (np.asarray(v, dtype=np.float64) for v in (centre, normal, u))
    n, u = n / np.linalg.norm(n), u / np.linalg.norm(u)
    v = np.cross(n, u)
    a = np.arange(-width_m / 2, width_m / 2 + 1e-9, SPACING_M)
    b = np.arange(-height_m / 2, height_m / 2 + 1e-9, SPACING_M)
    aa, bb = np.meshgrid(a, b)
    pts = c + aa.reshape(-1, 1) * u + bb.reshape(-1, 1) * v
    (major, minor), (ax0, ax1) = (
        ((width_m, height_m), (u, v)) if width_m >= height_m else ((height_m, width_m), (v, u))
    )
    model = {
        "type": "plane", "normal": tuple(n), "offset": float(-n @ c), "centroid": tuple(c),
        "area": width_m * height_m, "extent": (major, minor), "axes": (tuple(ax0), tuple(ax1)),
        "height": float(c[2]),
    }  # fmt: skip
    return _noisy(pts), model


def tube(p0, p1, radius_m, *, facing=(0.0, -1.0, 0.3)):
    """Points on the half of a cylinder facing ``facing`` (a camera), and its model."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    axis = (p1 - p0) / np.linalg.norm(p1 - p0)
    if axis @ Z < 0 or (abs(axis @ Z) < 1e-9 and axis[np.argmax(np.abs(axis))] < 0):
        axis = -axis
    f = np.asarray(facing, float)
    b = f - (f @ axis) * axis
    b /= np.linalg.norm(b)
    c = np.cross(axis, b)
    length = float(np.linalg.norm(p1 - p0))
    t = np.arange(0.0, length + 1e-9, SPACING_M)
    ang = np.linspace(-np.pi / 2, np.pi / 2, max(int(np.pi * radius_m / SPACING_M), 6))
    ring = radius_m * (np.cos(ang)[:, None] * b + np.sin(ang)[:, None] * c)
    start = p0 if (p1 - p0) @ axis > 0 else p1
    pts = (start + t[:, None, None] * axis + ring[None]).reshape(-1, 3)
    centre = (p0 + p1) / 2
    model = {
        "type": "cylinder", "axis": tuple(axis), "center": tuple(centre), "radius": radius_m,
        "length": length, "height": float(centre[2]),
    }  # fmt: skip
    return _noisy(pts), model


def ball(centre, radius_m):
    """Points on the upper front of a sphere, and its model."""
    n = int(4 * np.pi * radius_m**2 / SPACING_M**2)
    k = np.arange(n) + 0.5
    z = 1 - 2 * k / n
    phi = np.pi * (1 + 5**0.5) * k
    d = np.stack([np.sqrt(1 - z**2) * np.cos(phi), np.sqrt(1 - z**2) * np.sin(phi), z], 1)
    d = d[d @ np.array([0.0, -0.8, 0.6]) > 0]
    c = np.asarray(centre, float)
    model = {"type": "sphere", "center": tuple(c), "radius": radius_m, "height": float(c[2])}
    return _noisy(c + radius_m * d), model


class Arrangement:
    """Named parts -> (points, model); ``run()`` builds primitives with shuffled ids."""

    def __init__(self) -> None:
        self.parts: dict[str, tuple[np.ndarray, dict]] = {}

    def add(self, name, part):
        self.parts[name] = part
        return self

    def run(self, *, up=Z, transform=None, params=None, id_offset=100, flying=None):
        names = list(self.parts)
        ids = id_offset + RNG.permutation(len(names))  # ids are not positions
        prims, pts, labels = [], [], []
        rot, shift = (np.eye(3), np.zeros(3)) if transform is None else transform
        for name, pid in zip(names, ids, strict=True):
            p, m = self.parts[name]
            m = _moved(m, rot, shift)
            cls = {"plane": Plane, "cylinder": Cylinder, "sphere": Sphere}[m["type"]]
            prims.append(cls(id=int(pid), n_points=len(p), rms=0.0, seed=0, **m))
            pts.append(p @ rot.T + shift)
            labels.append(np.full(len(p), pid))
        if flying is not None:  # (points, owner name) that the extraction got wrong
            fp, owner = flying
            pts.append(fp @ rot.T + shift)
            labels.append(np.full(len(fp), ids[names.index(owner)]))
        # unlabelled invalid points are ignored
        pts.append(np.full((5, 3), np.nan))
        labels.append(np.full(5, -1))
        res = attachment(
            prims, np.concatenate(pts), np.concatenate(labels), rot @ up, params=params
        )
        return {n: bool(f) for n, f in zip(names, res.free, strict=True)}, res


def _moved(m, rot, shift):
    m = dict(m)
    for key in ("normal", "axis"):
        if key in m:
            m[key] = tuple(rot @ np.asarray(m[key]))
    for key in ("centroid", "center"):
        if key in m:
            m[key] = tuple(rot @ np.asarray(m[key]) + shift)
    if "axes" in m:
        m["axes"] = tuple(tuple(rot @ np.asarray(a)) for a in m["axes"])
    if "offset" in m:
        n, c = np.asarray(m["normal"]), np.asarray(m["centroid"])
        m["offset"] = float(-n @ c)
    return m


def room() -> Arrangement:
    a = Arrangement()
    a.add("floor", rect([0, 0, 0], Z, [1, 0, 0], 4.0, 4.0))
    a.add("wall", rect([0, 2.0, 1.25], [0, -1, 0], [1, 0, 0], 4.0, 2.5))
    return a


def add_box(a: Arrangement, x, y, *, sx=0.5, sy=0.4, sz=0.4) -> Arrangement:
    a.add("box_top", rect([x, y, sz], Z, [1, 0, 0], sx, sy))
    a.add("box_front", rect([x, y - sy / 2, sz / 2], [0, -1, 0], [1, 0, 0], sx, sz))
    a.add("box_left", rect([x - sx / 2, y, sz / 2], [-1, 0, 0], [0, 1, 0], sy, sz))
    a.add("box_right", rect([x + sx / 2, y, sz / 2], [1, 0, 0], [0, 1, 0], sy, sz))
    return a


def add_chair(a: Arrangement, x, y, *, hidden_joint: bool = False) -> Arrangement:
    a.add("chair_seat", rect([x, y, 0.45], Z, [1, 0, 0], 0.44, 0.44))
    a.add("chair_back", rect([x, y + 0.21, 0.70], [0, -1, 0], [1, 0, 0], 0.42, 0.40))
    for k, (sx, sy) in enumerate([(-1, -1), (1, -1), (1, 1), (-1, 1)]):
        foot = np.array([x + 0.19 * sx, y + 0.19 * sy, 0.0])
        top = 0.29 if hidden_joint and k == 2 else 0.45
        a.add(f"chair_leg_{k}", tube(foot, foot + top * Z, 0.015))
    return a


def add_pipe_on_posts(a, *, length_m=1.5, posts_x=(-0.6, 0.6), y=1.2, radius_m=0.045):
    z = 1.0
    a.add("pipe", tube([-length_m / 2, y, z], [length_m / 2, y, z], radius_m))
    for k, x in enumerate(posts_x):
        a.add(f"post_{k}", tube([x, y, 0.0], [x, y, z - radius_m], 0.02))
    return a


# ------------------------------------------------------------------------------------------
# rules, one arrangement each


def test_box_on_the_floor_is_free_and_the_room_is_attached():
    free, res = add_box(room(), 0.7, 0.5).run()
    assert not free["floor"] and not free["wall"]
    assert all(free[f"box_{s}"] for s in ("top", "front", "left", "right")), res.reason
    assert len(set(res.body[2:6])) == 1  # one body


def test_box_against_the_wall_is_attached():
    free, res = add_box(room(), 0.7, 2.0 - 0.2).run()
    assert not any(free[f"box_{s}"] for s in ("top", "front", "left", "right")), res.reason


def test_pipe_lying_on_posts_is_free_and_the_posts_are_attached():
    free, res = add_pipe_on_posts(room()).run()
    assert free["pipe"], res.reason
    assert not free["post_0"] and not free["post_1"], res.reason


def test_rail_ending_on_its_posts_is_attached():
    a = add_pipe_on_posts(room(), length_m=1.2, radius_m=0.02)
    free, res = a.run()
    assert not free["pipe"], res.reason
    free, _ = a.run(params=AttachmentParams(end_overhang_m=-1.0))  # lies stably otherwise
    assert free["pipe"]


def test_long_rail_on_posts_is_structure():
    free, res = add_pipe_on_posts(room(), length_m=2.6, posts_x=(-1.0, 0.0, 1.0)).run()
    assert not any(free.values()), res.reason


def test_pipe_on_one_post_cannot_lie_there():
    a = room()
    a.add("pipe", tube([-0.75, 1.2, 1.0], [0.75, 1.2, 1.0], 0.045))
    a.add("post_0", tube([-0.6, 1.2, 0.0], [-0.6, 1.2, 0.955], 0.02))
    free, res = a.run()
    assert not free["pipe"] and not free["post_0"], res.reason


def test_lone_post_is_attached_and_a_ball_is_free():
    a = room()
    a.add("post", tube([0.5, 0.0, 0.0], [0.5, 0.0, 1.0], 0.02))
    a.add("ball", ball([-0.5, 0.0, 0.11], 0.11))
    free, res = a.run()
    assert not free["post"], res.reason
    assert free["ball"], res.reason


@pytest.mark.parametrize("hidden_joint", [False, True])
def test_chair_is_free_even_with_a_leg_joint_hidden(hidden_joint):
    a = add_chair(room(), -0.9, 0.6, hidden_joint=hidden_joint)
    free, res = a.run()
    chair = [n for n in free if n.startswith("chair")]
    assert all(free[n] for n in chair), dict(zip(free, res.reason, strict=True))
    if hidden_joint:  # the control: a three-legged chair leaning back cannot stand
        free, _ = a.run(params=AttachmentParams(leg_width_m=0.0))
        assert not all(free[n] for n in chair)


def kitchen() -> Arrangement:
    a = room()
    a.add("counter_top", rect([0, 1.75, 0.9], Z, [1, 0, 0], 1.2, 0.5))
    a.add("front", rect([0, 1.5, 0.45], [0, -1, 0], [1, 0, 0], 1.2, 0.9))
    a.add("handle", tube([-0.1, 1.5 - 0.03, 0.75], [0.1, 1.5 - 0.03, 0.75], 0.01))
    a.add("mug", tube([0.3, 1.75, 0.9], [0.3, 1.75, 1.0], 0.04))
    a.add("ball", ball([-0.3, 1.75, 0.97], 0.07))
    return a


def test_counter_against_the_wall_is_attached_what_stands_on_it_is_free():
    free, res = kitchen().run()
    reasons = dict(zip(free, res.reason, strict=True))
    assert not free["counter_top"] and not free["front"] and not free["handle"], reasons
    assert free["mug"] and free["ball"], reasons


def test_something_touching_nothing_is_held_by_something_unseen():
    a = room()
    a.add("bar", tube([-0.3, 0.0, 1.5], [0.3, 0.0, 1.5], 0.02))
    free, _ = a.run()
    assert not free["bar"]
    free, _ = a.run(params=AttachmentParams(floating_attached=False))
    assert free["bar"]


def test_flying_pixels_between_pipe_and_wall_do_not_fix_the_pipe():
    a = add_pipe_on_posts(room(), y=1.55)
    # a sparse band of points (one per 3 cm) from the pipe's top to the wall, labelled as a
    # plane of its own
    xs, ys = np.meshgrid(np.arange(-0.7, 0.7, 0.03), np.arange(1.6, 1.99, 0.03))
    band = np.column_stack([xs.ravel(), ys.ravel(), np.full(xs.size, 1.03)])
    a.add("band", (_noisy(band), rect([0, 1.8, 1.03], Z, [1, 0, 0], 1.4, 0.4)[1]))
    free, res = a.run()
    assert free["pipe"], dict(zip(free, res.reason, strict=True))
    # the control: without the flying-pixel rules the band fixes the pipe to the wall
    free, _ = a.run(params=AttachmentParams(sparse_fraction=2.0, min_cell_points=1))
    assert not free["pipe"]


def test_wall_points_in_a_horizontal_plane_do_not_fix_the_pipe():
    # a strip of the wall at the pipe's height, wrongly labelled as the pipe-top plane
    a = add_pipe_on_posts(room(), y=1.55)
    top, model = rect([0, 1.555, 1.045], Z, [1, 0, 0], 1.4, 0.06)
    strip = rect([0, 2.0, 1.045], [0, -1, 0], [1, 0, 0], 1.4, 0.03)[0]
    a.add("pipe_top", (np.concatenate([top, strip]), model))
    free, res = a.run()
    assert free["pipe"], dict(zip(free, res.reason, strict=True))
    free, _ = a.run(params=AttachmentParams(surface_angle_deg=1e-3))  # the control
    assert not free["pipe"]


def test_verdicts_do_not_depend_on_frame_ids_or_order():
    base, _ = add_chair(add_box(kitchen(), 0.7, 0.4), -0.9, 0.4).run()
    angle = np.radians(35.0)
    rot = np.array(
        [[1, 0, 0], [0, np.cos(angle), -np.sin(angle)], [0, np.sin(angle), np.cos(angle)]]
    ) @ np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1.0]])
    moved, _ = add_chair(add_box(kitchen(), 0.7, 0.4), -0.9, 0.4).run(
        transform=(rot, np.array([1000.0, -500.0, 20.0])), id_offset=7
    )
    assert moved == base
    assert sum(base.values()) >= 10  # box, chair, mug, ball


def test_free_standing_is_the_free_column():
    a = kitchen()
    free, res = a.run()
    assert list(free.values()) == list(res.free)
    assert res.contacts.shape[1] == 2 and len(res.contacts) >= 5


def test_empty_and_pointless_primitives():
    res = attachment([], np.zeros((0, 3)), np.zeros(0, int), Z)
    assert res.free.shape == (0,)
    p = Plane(
        id=3, n_points=0, rms=0.0, seed=0, normal=(0, 0, 1), offset=0.0, centroid=(0, 0, 0),
        area=1.0, extent=(1.0, 1.0), axes=((1, 0, 0), (0, 1, 0)),
    )  # fmt: skip
    out = free_standing([p], np.zeros((4, 3)), np.full(4, -1), Z)
    assert out.tolist() == [False]  # no points: touches nothing, held by something unseen


def test_primitives_far_apart_touch_nothing():
    # two wall patches 3 m apart: no sample lies within tolerance of the other's (the one-pass
    # contact search once failed on an empty result instead of returning no contacts)
    rng = np.random.default_rng(0)
    patches, prims = [], []
    for k, x in enumerate((0.0, 3.0)):
        yz = rng.uniform(0.5, 1.5, size=(2000, 2))
        patches.append(np.column_stack([np.full(2000, x), yz]))
        prims.append(
            Plane(
                id=k, n_points=2000, rms=0.0, seed=0, normal=(1, 0, 0), offset=-x,
                centroid=(x, 1.0, 1.0), area=1.0, extent=(1.0, 1.0),
                axes=((0, 1, 0), (0, 0, 1)),
            )
        )  # fmt: skip
    labels = np.repeat([0, 1], 2000)
    out = free_standing(prims, np.concatenate(patches), labels, Z)
    assert out.shape == (2,)  # judged, not failed: neither touches anything


# ------------------------------------------------------------------------------------------
# fast paths: they must give what the plain computations give


def _clouds(seed, *, n_owners=4):
    """Labelled points of a few rotated, noisy surfaces (a patch with holes, a tube) and stray
    clumps near them, with unlabelled NaN points between."""
    rng = np.random.default_rng(seed)
    pts, lab = [], []
    for k in range(n_owners):
        u, v = rng.uniform(-0.6, 0.6, (2, rng.integers(3000, 9000)))
        if k % 2:
            surf = np.stack([u, v, 0.02 * np.sin(5 * u)], 1)
            surf = surf[(np.abs(u) > 0.1) | (np.abs(v) > 0.15)]  # a slot: two parts or one
        else:
            a = np.pi * (u + 0.6)
            surf = np.stack([0.1 * np.cos(a), 0.1 * np.sin(a), v], 1)
        clumps = rng.normal(0, 0.01, (rng.integers(1, 6), rng.integers(2, 40), 3))
        clumps += rng.uniform(-0.8, 0.8, (len(clumps), 1, 3))
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        cloud = np.concatenate([surf, clumps.reshape(-1, 3)]) @ q.T + rng.uniform(-0.3, 0.3, 3)
        pts.append(cloud + rng.normal(0, 0.002, cloud.shape))
        lab.append(np.full(len(cloud), k))
    pts.append(np.full((7, 3), np.nan))
    lab.append(np.full(7, -1))
    order = rng.permutation(sum(len(x) for x in lab))
    return np.concatenate(pts)[order], np.concatenate(lab)[order]


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize(("spacing_m", "link_m"), [(0.02, 0.06), (0.02, 0.045), (0.01, 0.06)])
def test_main_parts_are_those_of_euclidean_clusters(seed, spacing_m, link_m):
    from afford.geometry.attachment import samples as att
    from afford.geometry.cluster import euclidean_clusters

    pts, pos = _clouds(seed)
    params = AttachmentParams(sample_spacing_m=spacing_m, part_link_m=link_m)
    cells = att._first_per_cell(pts, pos, spacing_m)
    p, o = pts[cells.first], cells.owner
    # the cells: each is one owner's, and holds its points' count
    cell = np.floor((pts[pos >= 0] - pts[pos >= 0].min(axis=0)) / spacing_m).astype(int)
    pairs = np.unique(np.column_stack([pos[pos >= 0], cell]), axis=0, return_counts=True)
    assert len(p) == len(pairs[0]) and sorted(cells.count) == sorted(pairs[1])
    assert (pos[cells.first] == o).all() and (np.diff(cells.key) > 0).all()
    on = np.flatnonzero(np.random.default_rng(seed).random(len(p)) < 0.9)  # a filter before
    got = att._main_parts(p, o, on, params)
    want = np.ones(len(on), bool)
    for k in np.unique(o[on]):
        idx = np.flatnonzero(o[on] == k)
        if len(idx) < 2 * params.min_part_samples:
            continue
        lab = euclidean_clusters(p[on[idx]], tolerance_m=link_m)
        sizes = np.bincount(lab)
        want[idx] = sizes[lab] >= max(params.min_part_samples, params.min_part_fraction * sizes[0])
    assert np.array_equal(got, want)
    assert (~want).sum() > 0  # stray clumps were dropped


@pytest.mark.parametrize("seed", range(3))
def test_owner_clusters_are_each_owners_euclidean_clusters_and_survive_far_samples(seed):
    from afford.geometry.attachment import samples as att
    from afford.geometry.cluster import radius_components

    rng = np.random.default_rng(seed)
    pts, pos = _clouds(seed, n_owners=3)
    q, oq = pts[pos >= 0], pos[pos >= 0].astype(np.int64)
    q = q[:: 1 + seed]  # sparser: more parts
    oq = oq[:: 1 + seed]

    def same_partition(got, own):
        for k in np.unique(own):
            idx = np.flatnonzero(own == k)
            want = radius_components(q[idx], 0.03)
            # one-to-one between the kernel's labels and the reference's on each owner
            pairs = np.unique(np.column_stack([got[idx], want]), axis=0)
            assert len(pairs) == len(np.unique(want)) == len(np.unique(got[idx]))
        assert not set(got[own == 0]) & set(got[own != 0])  # no part spans two owners

    same_partition(att._owner_clusters(q, oq, 3, 0.03), oq)
    far = q.copy()
    far[rng.integers(len(q))] = (1e9, -1e9, 1e9)  # no code per cell of the box: gaps closed
    q = far
    same_partition(att._owner_clusters(q, oq, 3, 0.03), oq)


def test_segment_medians_are_numpys():
    from afford.geometry.attachment.contacts import _segment_medians

    rng = np.random.default_rng(3)
    counts = rng.integers(1, 12, 200)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    values = rng.normal(size=int(counts.sum())).round(2)  # ties
    want = [np.median(values[s : s + c]) for s, c in zip(starts, counts, strict=True)]
    assert _segment_medians(values, starts, counts).tolist() == want


def test_plane_mark_kernel_is_the_numpy_column_pass():
    from afford.geometry._compiled import kernel

    rng = np.random.default_rng(5)
    q = rng.uniform(-1, 1, (3000, 3))
    own = rng.integers(0, 6, len(q)).astype(np.int64)
    plane = np.array([0, 2, 3, 5], dtype=np.int64)
    normals = rng.normal(size=(4, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    offsets = rng.uniform(-0.5, 0.5, 4)
    lo, hi = rng.uniform(-1, 0, (4, 3)), rng.uniform(0, 1, (4, 3))
    dot = np.ascontiguousarray(q @ normals.T)
    got = np.zeros(len(q), np.uint8)
    got[:5] = 1  # marks already set stay
    kernel("attachment._sample_kernels").mark_on_other_plane(
        dot, offsets, 0.05, own, plane, lo, hi, q, got
    )
    on = (np.abs(dot + offsets) <= 0.05) & (own[:, None] != plane[None])
    inside = ((q[:, None] >= lo[None]) & (q[:, None] <= hi[None])).all(axis=2)
    want = (on & inside).any(axis=1)
    want[:5] = True
    assert 50 < want.sum() < len(q) and np.array_equal(got.view(bool), want)


def test_parts_join_neither_across_primitives_nor_across_the_grid_edge():
    from afford.geometry.attachment import samples as att

    g = np.arange(0.0, 1.0, 0.01)
    floor = np.stack(np.meshgrid(g, g), -1).reshape(-1, 2)
    floor = np.column_stack([floor, np.zeros(len(floor))])  # owner 0, the lowest cells
    line = np.arange(15)[:, None] * np.array([0.025, 0, 0])
    top = line + np.array([0.3, 0.3, 1.0])  # owner 0, the highest cells: a stray row far above
    wall = np.stack(np.meshgrid(0.6 + g[:30], 0.5 + g[:30]), -1).reshape(-1, 2)
    wall = np.column_stack([np.full(len(wall), 0.5), wall])  # owner 1
    stray = line + np.array([0.3, 0.2, 0.02])  # owner 1 too, lying on the floor
    wall = np.concatenate([wall, stray])
    pts = np.concatenate([floor, top, wall])
    pos = np.repeat([0, 0, 1], [len(floor), len(top), len(wall)])
    cells = att._first_per_cell(pts, pos, 0.02)
    p, o = pts[cells.first], cells.owner
    on = np.arange(len(p))
    keep = att._main_parts(p, o, on, AttachmentParams())
    dropped = p[~keep]
    assert len(dropped) == 30  # both rows; neither joins through the floor or the grid's edge
    assert set(np.round(dropped[:, 2], 2)) == {1.0, 0.02}


@pytest.mark.parametrize("n_cams", [1, 6, 40])
def test_range_to_the_nearest_sensor_is_the_kd_tree_one(n_cams):
    from afford.geometry.noise import nearest_sensor_distance
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(n_cams)
    samples, cams = rng.uniform(-3, 3, (5000, 3)), rng.uniform(-3, 3, (n_cams, 3))
    want = cKDTree(cams).query(samples)[0]
    np.testing.assert_allclose(nearest_sensor_distance(samples, cams), want, rtol=1e-14)
    assert nearest_sensor_distance(samples[:0], cams).shape == (0,)


@pytest.mark.parametrize("dtype", [np.int8, np.uint16, np.int32, np.int64])
def test_labels_of_any_integer_type(dtype):
    a = add_box(room(), 0.0, 0.5)
    prims, pts, lab = [], [], []
    for k, (p, m) in enumerate(a.parts.values()):
        cls = {"plane": Plane, "cylinder": Cylinder, "sphere": Sphere}[m["type"]]
        prims.append(cls(id=k + 3, n_points=len(p), rms=0.0, seed=0, **m))
        pts.append(p)
        lab.append(np.full(len(p), k + 3))
    pts, lab = np.concatenate(pts), np.concatenate(lab)
    lab[::50] = -1 if np.issubdtype(dtype, np.signedinteger) else 0  # 0 names no primitive
    if not np.issubdtype(dtype, np.signedinteger):
        with pytest.raises(AttachmentInputError, match=r"^labels: \d+ points carry the id"):
            attachment(prims, pts, lab.astype(dtype), Z)
        lab[::50] = 3
    base = attachment(prims, pts, lab.astype(np.int64), Z)
    res = attachment(prims, pts, lab.astype(dtype), Z)
    assert res.reason == base.reason and res.free.tolist() == base.free.tolist()
    assert base.free.tolist() == [False, False, True, True, True, True]
    if np.issubdtype(dtype, np.signedinteger):
        lab[::70] = -7  # any negative label means none
        assert attachment(prims, pts, lab.astype(dtype), Z).free.tolist() == base.free.tolist()


def test_contacts_are_the_samples_within_tolerance_of_the_other():
    from afford.geometry.attachment import api as att
    from scipy.spatial import cKDTree

    a = add_pipe_on_posts(add_chair(add_box(kitchen(), 0.7, 0.4), -0.9, 0.4))
    prims, pts, lab = [], [], []
    for k, (p, m) in enumerate(a.parts.values()):
        cls = {"plane": Plane, "cylinder": Cylinder, "sphere": Sphere}[m["type"]]
        prims.append(cls(id=k, n_points=len(p), rms=0.0, seed=0, **m))
        pts.append(p)
        lab.append(np.full(len(p), k))
    pts, pos = att._check_points_labels(np.concatenate(pts), np.concatenate(lab), prims)
    w = att._world(prims, pts, pos, Z, None, AttachmentParams())
    assert max(len(s) for s in w.own) > 4096  # the floor takes the sorted-slab path
    got = {(c.i, c.j): (c.si.tolist(), c.sj.tolist()) for c in att._contacts(w)}
    want, trees = {}, [cKDTree(w.samples[s]) for s in w.own]
    for i in range(len(prims)):
        for j in range(i + 1, len(prims)):
            di = trees[j].query(w.samples[w.own[i]])[0]
            dj = trees[i].query(w.samples[w.own[j]])[0]
            ci, cj = w.own[i][di <= w.tol[w.own[i]]], w.own[j][dj <= w.tol[w.own[j]]]
            if len(ci) and len(cj) and len(ci) + len(cj) >= 3:
                want[(i, j)] = (ci.tolist(), cj.tolist())
    assert got == want
    assert len(want) >= 15


# ------------------------------------------------------------------------------------------
# bad input


@pytest.fixture(scope="module")
def small():
    pts, m = rect([0, 0, 0], Z, [1, 0, 0], 1.0, 1.0)
    return [Plane(id=0, n_points=len(pts), rms=0.0, seed=0, **m)], pts, np.zeros(len(pts), int)


@pytest.mark.parametrize(
    ("change", "field"),
    [
        (lambda p, x, lab: (p, x[:, :2], lab), "points"),
        (lambda p, x, lab: (p, x, lab[:-1]), "labels"),
        (lambda p, x, lab: (p, x, lab.astype(float)), "labels"),
        (lambda p, x, lab: (p, x, lab + 5), "labels"),
        (
            lambda p, x, lab: (p, np.where(np.arange(len(x))[:, None] == 0, np.nan, x), lab),
            "points",
        ),
        (lambda p, x, lab: (p + p, x, lab), "primitives"),
    ],
)
def test_bad_input_names_the_field(small, change, field):
    prims, pts, lab = change(*small)
    with pytest.raises(AttachmentInputError, match=rf"^{field}:"):
        attachment(prims, pts, lab, Z)


def test_far_flung_points_and_points_too_far_apart(small):
    prims, pts, lab = small
    base = attachment(prims, pts, lab, Z)
    far = pts.copy()
    far[0] = (1e11, -1e11, 1e11)  # a labelled stray far away: no code per cell of the box;
    res = attachment(prims, far, lab, Z)  # the gaps between occupied cells are closed instead
    assert res.reason == base.reason and res.free.tolist() == base.free.tolist()
    far[0] = (1e15, 0.0, 0.0)
    with pytest.raises(AttachmentInputError, match=r"^points: labelled points too far apart"):
        attachment(prims, far, lab, Z)


def test_bad_up_cameras_and_params(small):
    prims, pts, lab = small
    with pytest.raises(AttachmentInputError, match=r"^up"):
        attachment(prims, pts, lab, [0, 0, 0])
    with pytest.raises(AttachmentInputError, match=r"^up"):
        attachment(prims, pts, lab, [0, 1])
    with pytest.raises(AttachmentInputError, match=r"^camera_origins"):
        attachment(prims, pts, lab, Z, camera_origins=np.zeros((2, 2)))
    with pytest.raises(AttachmentInputError, match=r"^params\.contact_gap_m"):
        AttachmentParams(contact_gap_m=-1.0)
    with pytest.raises(AttachmentInputError, match=r"^params\.sensor"):
        AttachmentParams(sensor="sonar")
    assert issubclass(AttachmentInputError, ValueError)


# ------------------------------------------------------------------------------------------
# generated scenes

synthetic = pytest.importorskip("afford.geometry.synthetic")

#: Ground-truth parts that are attached; all other parts are free. The obstacle pipe lies
#: loose on its posts (the paper lifts it) and chair legs are part of a free chair.
ATTACHED_PARTS = re.compile(
    r"floor|wall|riser|tread|stair_side|handrail|pipe_\d|pipe_support|counter_top|sideboard"
    r"|door|handle"
)


def _agreement(synth, prims, labels):
    res = attachment(
        prims, synth.scene.points, labels, synth.scene.up,
        camera_origins=synth.scene.camera_origins,
    )  # fmt: skip
    wrong, n = [], 0
    for k, p in enumerate(prims):
        gt = synth.labels[labels == p.id]
        gt = gt[gt >= 0]
        if len(gt) == 0:
            continue
        part = synth.parts[int(np.bincount(gt).argmax())]
        n += 1
        if bool(res.free[k]) == bool(ATTACHED_PARTS.search(part)):
            wrong.append(f"#{p.id} {part}: {res.reason[k]}")
    return 1 - len(wrong) / max(n, 1), wrong


@pytest.fixture(scope="module")
def generated():
    return {n: synthetic.make_scene(n, n_views=3, seed=0) for n in synthetic.SCENES}


def test_every_part_of_the_generated_scenes_has_a_truth(generated):
    parts = {p for s in generated.values() for p in s.parts}
    free = {p for p in parts if not ATTACHED_PARTS.search(p)}
    assert free == {
        "chair_seat", "chair_back", "chair_leg_0", "chair_leg_1", "chair_leg_2",
        "chair_leg_3", "box_top", "box_front", "box_left", "box_right", "pipe", "ball", "mug",
    }  # fmt: skip


@pytest.mark.parametrize("name", ["obstacle", "tunnel", "staircase", "kitchen"])
def test_ground_truth_primitives_agree(generated, name):
    s = generated[name]
    acc, wrong = _agreement(s, s.primitives, s.labels)
    assert acc == 1.0, wrong  # measured 1.00 on every scene (seed 0)


@pytest.mark.parametrize("name", ["obstacle", "kitchen"])
def test_extracted_primitives_agree(generated, name):
    from afford.geometry.decompose import extract_primitives

    s = generated[name]
    ex = extract_primitives(s.scene, seed=0)
    acc, wrong = _agreement(s, ex.primitives, ex.labels)
    # measured 1.00 on both (seed 0); over seeds 0-5 and all scenes 351/353 (bench)
    assert acc >= 0.9, wrong

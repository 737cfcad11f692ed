"""Supervoxel patches: coverage, size, connectivity."""

from __future__ import annotations

import numpy as np
from afford.geometry.segment import supervoxel_patches, supervoxels
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components


def test_patches_cover_valid_points_and_have_seed_size(table_scene):
    pts, _, cam = table_scene
    seed_m = 0.05
    p = supervoxel_patches(pts, camera_origins=cam[None], seed_m=seed_m)
    valid = np.isfinite(pts).all(axis=1)
    assert (p.labels[~valid] == -1).all()
    assert (p.labels[valid] >= 0).all()
    assert p.n_points.sum() == valid.sum()
    # the table is ~1.2 m x 0.9 m seen: about one patch per seed cell, not a handful, not one
    # per voxel
    area = 1.2 * 0.9
    assert 0.3 * area / seed_m**2 < p.n_patches < 3 * area / seed_m**2
    # patches are compact: the big ones span about a seed spacing
    big = np.flatnonzero(p.n_voxels >= 20)
    lab = p.labels[valid]
    q = pts[valid]
    ext = [np.ptp(q[lab == i], axis=0).max() for i in big[:50]]
    assert np.median(ext) < 2.5 * seed_m
    # normals are unit and face the camera
    assert np.allclose(np.linalg.norm(p.normals, axis=1), 1.0)
    assert (np.einsum("ij,ij->i", p.normals, cam - p.centroids) > 0).all()


def test_each_patch_is_connected(table_scene):
    pts, _, cam = table_scene
    p = supervoxel_patches(pts, camera_origins=cam[None])
    e = p.grid.edges
    same = p.voxel_patch[e[:, 0]] == p.voxel_patch[e[:, 1]]
    n = p.grid.n_voxels
    g = coo_matrix((np.ones(same.sum()), (e[same, 0], e[same, 1])), shape=(n, n))
    n_comp, _ = connected_components(g, directed=False)
    assert n_comp == p.n_patches
    # adjacency lists each touching pair once, i < j
    assert (p.adjacency[:, 0] < p.adjacency[:, 1]).all()
    assert len(np.unique(p.adjacency, axis=0)) == len(p.adjacency)


def test_supervoxels_returns_patch_labels(table_scene):
    pts, _, cam = table_scene
    lab = supervoxels(pts, camera_origins=cam[None])
    assert np.array_equal(lab, supervoxel_patches(pts, camera_origins=cam[None]).labels)


def test_given_normals_are_used():
    rng = np.random.default_rng(1)
    pts = np.c_[rng.uniform(-0.3, 0.3, (20000, 2)), 0.001 * rng.standard_normal(20000)]
    normals = np.tile([0.0, 0.0, -1.0], (len(pts), 1))  # deliberately facing away from z+
    p = supervoxel_patches(pts, normals, camera_origins=[[0, 0, 1.0]], patch_normals="mean")
    assert np.allclose(p.normals, [0, 0, -1.0])
    # least-variance patch normals keep the caller's orientation
    p = supervoxel_patches(pts, normals, camera_origins=[[0, 0, 1.0]], patch_normals="pca")
    assert (p.normals @ [0, 0, -1.0] > 0.99).all()

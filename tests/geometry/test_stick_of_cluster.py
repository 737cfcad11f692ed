"""The thin pass's fallback: the cylinder along a fine cluster's own long axis, or none."""

import numpy as np
from afford.geometry.decompose import ExtractParams
from afford.geometry.decompose.thin import _plausible_thin, _stick_of_cluster


def _leg(rng, n=1200, r=0.015, height=0.4, sigma=0.004):
    """A 15 mm leg seen over half its circumference, range noise along the view (-y)."""
    phi = rng.uniform(-np.pi / 2, np.pi / 2, n)
    rho = r + rng.normal(0, sigma, n)
    return np.column_stack([rho * np.sin(phi), -rho * np.cos(phi), rng.uniform(0, height, n)])


def test_a_leg_cluster_gives_its_cylinder():
    pts = _leg(np.random.default_rng(0))
    members = np.arange(len(pts))
    f = _stick_of_cluster(
        pts, members, np.full(len(pts), 0.012), ExtractParams(), seed=0, segment=-2
    )
    assert f is not None and f.shape == "cylinder"
    assert abs(abs(f.params["axis"][2]) - 1.0) < 0.01  # along the leg
    assert 0.01 <= f.params["radius"] <= 0.025
    assert len(f.voxels) > 0.9 * len(pts)
    assert _plausible_thin(f, pts[f.voxels])


def test_a_flat_strip_or_a_small_blob_gives_none():
    rng = np.random.default_rng(1)
    strip = np.column_stack([rng.uniform(-0.04, 0.04, 1200), rng.normal(0, 0.001, 1200),
                             rng.uniform(0, 0.4, 1200)])  # fmt: skip
    eps = np.full(1200, 0.012)
    assert (
        _stick_of_cluster(strip, np.arange(1200), eps, ExtractParams(), seed=0, segment=-2) is None
    )
    blob = _leg(rng, n=140)  # fewer than 2 thin_tau_min inliers: no sample proposed it
    assert (
        _stick_of_cluster(blob, np.arange(140), eps[:140], ExtractParams(), seed=0, segment=-2)
        is None
    )

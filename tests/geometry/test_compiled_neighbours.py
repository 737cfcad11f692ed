"""The compiled contact search (`touching_others`) against KD-tree queries pair by pair, and
the rim-only percentile spreads of the plane properties against ``np.percentile``, bit for bit."""

from __future__ import annotations

import numpy as np
from afford.geometry.neighbours import touching_others
from afford.geometry.properties import _percentiles, _spreads
from scipy.spatial import cKDTree


def test_touching_others_is_the_pairwise_nearest_distance_test():
    rng = np.random.default_rng(5)
    for _ in range(20):
        n_owner = int(rng.integers(2, 7))
        sizes = rng.integers(0, 400, n_owner)
        parts = [rng.uniform(0, 1, (int(s), 3)) * rng.uniform(0.2, 1.0) for s in sizes]
        pts = np.concatenate(parts) if sum(sizes) else np.zeros((0, 3))
        owner = np.repeat(np.arange(n_owner), sizes)
        upper = float(rng.uniform(0.02, 0.3))
        tol = rng.uniform(0.3, 1.0, len(pts)) * upper
        tol[: len(tol) // 7] = upper  # some at the bound, which is strict
        want = set()
        for a in range(n_owner):
            for b in range(n_owner):
                if a == b or not sizes[a] or not sizes[b]:
                    continue
                ia, ib = np.flatnonzero(owner == a), np.flatnonzero(owner == b)
                d = cKDTree(pts[ib]).query(pts[ia], distance_upper_bound=upper)[0]
                want.update((int(i), b) for i in ia[d <= tol[ia]])
        i, o = touching_others(pts, owner, tol, upper)
        got = set(zip(i.tolist(), o.tolist(), strict=True))
        assert len(got) == len(i) and got == want


def test_spreads_and_percentiles_equal_numpys_to_the_bit():
    rng = np.random.default_rng(2)
    for trial in range(300):
        n = int(rng.integers(2, 9000))
        kind = trial % 4
        if kind == 0:
            a = rng.normal(size=(7, n))
        elif kind == 1:
            a = rng.uniform(size=(5, n)).round(2)  # many ties
        elif kind == 2:
            a = np.cumsum(rng.normal(size=(3, n)), axis=1)
        else:
            a = rng.integers(0, 5, (4, n)).astype(float)
        low, high = np.percentile(a, [0.5, 99.5], axis=1)
        assert np.array_equal(_spreads(a, (0.5, 99.5)), high - low)
        got_low, got_high = _percentiles(a.T.copy().T, (0.5, 99.5))  # a column-major view too
        assert np.array_equal(got_low, low) and np.array_equal(got_high, high)

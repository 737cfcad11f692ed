"""The compiled MSAC scoring (`afford.geometry.fit._ransac_kernels`, behind
`ransac.scores_by_block`) against the numpy formulas it replaced: `msac` of each shape's
`residuals` over all points at once.

Same inlier masks exactly; scores equal to 1e-12 relative (the only difference is the order
of the summation). Points in a 10 m box, normals random: every branch of the thresholds."""

import numpy as np
import pytest
from afford.geometry.fit import cylinder, plane, ransac, sphere


def _hypotheses(rng, k):
    axis = rng.normal(size=(k, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    return {
        cylinder: {
            "axis": axis,
            "axis_point": rng.uniform(-3, 3, (k, 3)),
            "radius": rng.uniform(0.01, 2.0, k),
        },
        sphere: {"center": rng.uniform(-3, 3, (k, 3)), "radius": rng.uniform(0.05, 3.0, k)},
        plane: {"normal": axis, "offset": rng.uniform(-3, 3, k)},
    }


def _reference(mod, params, pts, nrm, eps, cos_min):
    """The numpy path of session 5: residuals as matrix products, then the MSAC gain."""
    dist, cos = mod.residuals(params, pts, nrm)
    return ransac.msac(dist, cos, eps, cos_min)


@pytest.mark.parametrize("mod", [plane, cylinder, sphere], ids=lambda m: m.NAME)
@pytest.mark.parametrize("seed", range(5))
def test_fused_scores_equal_the_numpy_formulas(mod, seed):
    rng = np.random.default_rng(seed)
    m = int(rng.integers(1, 9000))
    pts = rng.uniform(-5, 5, (m, 3))
    nrm = rng.normal(size=(m, 3))
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    # thresholds wide enough that a good share of points are inliers of some hypothesis
    eps = rng.uniform(0.05, 1.5, m)
    cos_min = rng.uniform(0.0, 0.9, m)
    params = _hypotheses(rng, int(rng.integers(1, 70)))[mod]
    want_inl, want = _reference(mod, params, pts, nrm, eps, cos_min)
    assert want_inl.any() and not want_inl.all()  # the test exercises both branches
    inl, got = ransac.scores_by_block(mod, params, pts, nrm, eps, cos_min, masks=True)
    assert np.array_equal(inl, want_inl)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
    # without masks: the same scores, bit for bit
    _, again = ransac.scores_by_block(mod, params, pts, nrm, eps, cos_min)
    assert np.array_equal(again, got)


@pytest.mark.parametrize("mod", [plane, cylinder, sphere], ids=lambda m: m.NAME)
def test_single_hypothesis_and_scalar_thresholds(mod):
    rng = np.random.default_rng(11)
    pts = rng.uniform(-2, 2, (3000, 3))
    nrm = rng.normal(size=(3000, 3))
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    batch = _hypotheses(rng, 4)[mod]
    one = ransac.one(batch, 2)
    eps, cos_min = 0.3, 0.2  # scalars broadcast over the points
    mask, score = ransac.score_single(mod.NAME, one, pts, nrm, eps, cos_min)
    want_mask, want = _reference(
        mod, ransac.batch_of(one), pts, nrm, np.full(3000, eps), np.full(3000, cos_min)
    )
    assert np.array_equal(mask, want_mask[0])
    assert score == pytest.approx(float(want[0]), rel=1e-12)


def test_points_on_the_surface_score_one_each():
    """A point exactly on a plane with its normal along the plane's gains 1 − 0² = 1."""
    pts = np.array([[0.0, 0.0, 1.0], [2.0, -1.0, 1.0], [0.0, 0.0, 1.5]])
    nrm = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [0.0, 0.0, 1.0]])
    params = {"normal": np.array([[0.0, 0.0, 1.0]]), "offset": np.array([-1.0])}
    inl, score = ransac.scores_by_block(plane, params, pts, nrm, 0.1, 0.9, masks=True)
    assert inl.tolist() == [[True, True, False]] and score.tolist() == [2.0]


def test_empty_inputs():
    params = _hypotheses(np.random.default_rng(0), 3)[cylinder]
    inl, score = ransac.scores_by_block(
        cylinder, params, np.zeros((0, 3)), np.zeros((0, 3)), 0.1, 0.5, masks=True
    )
    assert inl.shape == (3, 0) and score.tolist() == [0.0, 0.0, 0.0]


def test_non_contiguous_inputs_are_accepted():
    rng = np.random.default_rng(2)
    pts = rng.uniform(-1, 1, (400, 6))[:, ::2]  # strided views
    nrm = rng.normal(size=(400, 3))
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    params = _hypotheses(rng, 5)[sphere]
    eps, cos_min = np.full(400, 0.4), np.full(400, 0.1)
    want_inl, want = _reference(sphere, params, pts, nrm, eps, cos_min)
    inl, got = ransac.scores_by_block(sphere, params, pts, nrm, eps, cos_min, masks=True)
    assert np.array_equal(inl, want_inl)
    np.testing.assert_allclose(got, want, rtol=1e-12)

"""consolidate._eroded_pieces: scipy.ndimage's label of a 3×3 erosion, without scipy.ndimage."""

import numpy as np
import pytest
from afford.geometry.decompose.consolidate import _eroded_pieces
from scipy import ndimage


@pytest.mark.parametrize("seed", range(5))
def test_eroded_pieces_match_scipy_ndimage(seed):
    rng = np.random.default_rng(seed)
    for _ in range(60):
        h, w = rng.integers(1, 40, 2)
        mask = rng.random((h, w)) < rng.uniform(0.05, 0.5)
        mask = ndimage.binary_dilation(mask, iterations=int(rng.integers(1, 3)))
        want, n_want = ndimage.label(ndimage.binary_erosion(mask, structure=np.ones((3, 3))))
        got, n_got = _eroded_pieces(mask)
        assert n_got == n_want
        np.testing.assert_array_equal(got, want)


def test_a_neck_of_one_cell_splits_two_blocks():
    mask = np.zeros((7, 13), bool)
    mask[1:6, 1:6] = mask[1:6, 7:12] = True
    mask[3, 6] = True  # the neck
    pieces, n = _eroded_pieces(mask)
    assert n == 2
    assert pieces[3, 3] == 1 and pieces[3, 9] == 2 and pieces[3, 6] == 0

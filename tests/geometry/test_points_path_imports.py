"""The points path's start-up: no open3d, no scipy.spatial package, no csgraph (issue 14).

`afford.geometry._kdtree` loads scipy's KD-tree extension alone, without scipy.sparse and
scipy._lib._util (placeholders while it loads); a later ``import scipy.spatial`` must reuse
that very class, and its sparse output must reach the real scipy.sparse."""

import subprocess
import sys

CODE = """
import sys
import numpy as np
from afford.geometry.decompose.orchestrator import extract_primitives
from afford.geometry.normals import estimate_normals
from afford.geometry.fit.ransac import fit_shape
from afford.geometry._kdtree import cKDTree
rng = np.random.default_rng(0)
pts = np.c_[rng.uniform(0, 1, 3000), rng.uniform(0, 1, 3000), rng.normal(0, 0.001, 3000)]
nrm = estimate_normals(pts, radius_m=0.05, camera_origins=np.array([[0.5, 0.5, 1.0]]))
fit = fit_shape("plane", pts, nrm, threshold_m=0.005, rng=0)
assert fit, fit
heavy = [m for m in ("open3d", "scipy.spatial", "scipy.sparse", "scipy.sparse.csgraph",
                     "scipy.linalg", "scipy.special", "scipy._lib._util", "numpy.f2py")
         if m in sys.modules]
assert not heavy, heavy
assert "scipy.spatial._ckdtree" in sys.modules
import scipy.spatial
assert scipy.spatial.cKDTree is cKDTree
# the tree's sparse output reaches the real scipy.sparse, imported on first use
import scipy.sparse
tree = cKDTree(pts[:200])
m = tree.sparse_distance_matrix(tree, 0.05, output_type="coo_matrix")
assert isinstance(m, scipy.sparse.coo_matrix) and m.nnz > 200, m
print("ok")
"""


def test_points_path_loads_only_the_kd_tree():
    proc = subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip() == "ok"

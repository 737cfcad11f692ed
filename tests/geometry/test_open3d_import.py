"""geometry._open3d: open3d without its plotly/dash viewer until the viewer is called."""

import subprocess
import sys

CODE = """
import sys
import numpy as np
from afford.geometry._open3d import import_open3d
o3d = import_open3d()
assert "dash" not in sys.modules and "plotly" not in sys.modules, "viewer imported"
from afford.geometry.normals import estimate_normals
estimate_normals(np.random.default_rng(0).random((200, 3)), radius_m=0.2,
                 camera_origins=np.zeros((1, 3)))
assert "dash" not in sys.modules
pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.random.default_rng(0).random((20, 3))))
fig = o3d.visualization.get_plotly_fig([pcd])
assert type(fig).__name__ == "Figure", type(fig)
real = sys.modules["open3d.visualization.draw_plotly"]
assert not getattr(real, "_afford_deferred", False)
assert o3d.visualization.draw_plotly is real.draw_plotly
assert o3d.visualization.get_plotly_fig is real.get_plotly_fig
print("ok")
"""


def test_viewer_deferred_then_real_on_first_call():
    proc = subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip() == "ok"

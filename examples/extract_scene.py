"""Extract typed primitives from a scene with the Python API, as ``afford extract`` does.

    .venv/bin/python examples/extract_scene.py                       # a generated obstacle scene
    .venv/bin/python examples/extract_scene.py ../shared/scenes/pcl_table_scene_mug --up auto

Prints each primitive, writes ``extract.json``, ``labels.npy`` and ``primitives.png`` to ``--out``.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import numpy as np
from afford.extract import run_extract
from afford.figures import save_primitive_figure
from afford.progress import Progress


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scene", nargs="?", help="cloud file or scene folder (default: generated)")
    parser.add_argument("--up", default=None, help="X,Y,Z or auto")
    parser.add_argument("--out", type=Path, default=Path("out"), help="output folder")
    args = parser.parse_args()

    if args.scene is None:  # a built-in synthetic scene, saved like a recorded one
        from afford.geometry.synthetic import make_scene, save_scene

        folder = Path(tempfile.mkdtemp(prefix="afford-example-")) / "obstacle"
        save_scene(make_scene("obstacle", n_views=2, seed=0), folder)
        args.scene = folder

    # No params: ExtractParams()'s defaults, what `afford extract` runs without flags (the grid
    # path with its clutter stages on one organised frame, else the points path); pass
    # params={"path": "points"} for the points path on every scene.
    with Progress() as progress:  # stage, percentage and elapsed time on stderr
        result = run_extract(args.scene, up=args.up, seed=0, progress=progress)
    print(f"path: {result.to_json()['input']['extract_params']['path']}")

    scene = result.scene
    print(
        f"{scene.n_points} points ({scene.n_valid} valid), "
        f"up {np.round(scene.up, 3)} ({scene.up_source})"
    )
    for prim in sorted(result.primitives, key=lambda p: -p.n_points)[:15]:
        if prim.type == "plane":
            detail = f"normal {np.round(prim.normal, 2)}, area {prim.area:.2f} m²"
        else:
            detail = f"radius {prim.radius:.3f} m"
        print(f"  #{prim.id:<3d} {prim.type:<8s} {prim.n_points:>8d} points  {detail}")

    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "extract.json").write_text(json.dumps(result.to_json(), indent=2))
    np.save(args.out / "labels.npy", result.labels)  # one int32 per input point, -1 = none
    save_primitive_figure(scene, result.labels, result.primitives, args.out / "primitives.png")
    print(f"wrote {args.out}/extract.json, labels.npy, primitives.png")


if __name__ == "__main__":
    main()

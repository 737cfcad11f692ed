"""Primitive decomposition of a scene: Algorithm 1 of Kaiser et al., Humanoids 2015, and the
stages around it.

:func:`extract_primitives` turns a :class:`~afford.geometry.scene.Scene` into typed planes,
cylinders and spheres and a label per input point. One module per stage, in the order they
run (its Notes say what each does and where it departs from the paper):

- `prepare`: voxel cloud, normals and thresholds, segments;
- `algorithm1`: the paper's Algorithm 1 on each segment (`merge` joins fits of one surface);
- `assign`: every input point labelled with the primitive it lies on;
- `thin`: a fine pass for thin cylinders on the points left over;
- `consolidate`: pieces of one surface joined, step edges split (`split_steps`);
- `refit`: final refits on the raw points, typed primitives with their properties;
- `orchestrator`: :func:`extract_primitives`, which runs them and times each.

Parameters are :class:`ExtractParams`, the result an :class:`Extraction`.
"""

from typing import TYPE_CHECKING

from .params import Extraction, ExtractParams, Progress

if TYPE_CHECKING:
    from .consolidate import split_steps
    from .orchestrator import extract_primitives


def __getattr__(name: str):
    """The stages are imported when first used: `params` alone is what the organised-frame
    path (:mod:`afford.geometry.organised`) needs, without open3d and scipy.ndimage."""
    if name == "extract_primitives":
        from .orchestrator import extract_primitives

        return extract_primitives
    if name == "split_steps":
        from .consolidate import split_steps

        return split_steps
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["ExtractParams", "Extraction", "Progress", "extract_primitives", "split_steps"]

"""`extract_primitives`: the stages of the decomposition run in order, each timed."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import numpy as np

from .._blas import one_thread
from ..attachment import attachment
from ..noise import NOISE_MODELS, noise_from_data
from ..organised.grid import takes_grid
from ..scene import Scene
from ..voxel import voxel_downsample
from ._fits import _ranges, _thresholds
from .algorithm1 import coarse_pass
from .assign import _assign_raw
from .consolidate import _consolidate
from .merge import _merge_similar
from .params import Extraction, ExtractParams, Progress
from .prepare import voxel_normals, voxel_segments
from .refit import final_primitives
from .thin import _thin_pass


class _Stages:
    """Wall time per stage (``timings_s``) and the progress callback, in one place."""

    def __init__(self, progress: Progress | None) -> None:
        self.timings: dict[str, float] = {}
        self.started = time.perf_counter()
        self.notify: Progress = progress or (lambda stage, frac: None)

    @contextmanager
    def stage(self, name: str) -> Iterator[Callable[[float], None]]:
        """Announce ``name`` at 0 %, time it, and yield a ``report(fraction)`` for it."""
        t = time.perf_counter()
        self.notify(name, 0.0)
        yield lambda fraction: self.notify(name, fraction)
        self.timings[name] = time.perf_counter() - t


def extract_primitives(
    scene: Scene,
    *,
    params: ExtractParams | None = None,
    seed: int = 0,
    segments: np.ndarray | None = None,
    progress: Progress | None = None,
) -> Extraction:
    """Find planes, cylinders and spheres in ``scene`` and label every input point.

    Parameters
    ----------
    scene : Scene
        World-frame cloud with its up direction and sensor positions.
    params : ExtractParams, optional
        Tuning parameters; defaults suit depth cameras at 0.4-4 m. ``params.path`` ``"grid"``
        (or ``"auto"`` on one organised frame) hands the scene to the organised-frame path,
        :func:`afford.geometry.organised.extract_organised`, unless ``segments`` are given.
    seed : int
        Seeds every RANSAC iteration (each primitive records the seed of its iteration); the same
        seed and input give the same output.
    segments : (N,) int array, optional
        A segmentation of the input points (-1 = none), e.g. from LCCP. Without one, the
        Euclidean connected components of the voxel cloud are the segments.
    progress : callable(stage, fraction), optional
        Called as the work advances: each stage named below at 0.0 when it starts (``ransac``
        also as it advances), then ``("done", 1.0)``.

    Returns
    -------
    Extraction
        The primitives, one label per input point (primitive id or -1), the segment of each
        point, and ``timings_s`` per stage: ``voxel``, ``noise`` (bare clouds only),
        ``normals``, ``segments``, ``ransac``,
        ``assign``, ``thin``, ``consolidate``, ``properties``, ``attachment``, ``extract_total``.

    Raises
    ------
    ValueError
        Fewer valid points than τmin, or ``segments`` of the wrong length.

    Notes
    -----
    The stages, one module each in this package:

    1. ``voxel``, ``normals``, ``segments`` (`prepare`): the valid points are downsampled to a
       voxel grid of ``voxel_m``; normals are estimated on it by radius, the radius growing
       with range; each voxel gets its inlier thresholds (``eps_sigmas`` noise σ of the sensor
       model at its range, and a normal tolerance that widens with range); the segments are the
       given segmentation or the Euclidean connected components of the voxel cloud.
    2. ``ransac`` (`algorithm1`): the paper's Algorithm 1 on each segment, largest first, with
       segments of at most τmin voxels pooled into one; then fits of one surface that came back
       in pieces are merged (`merge`).
    3. ``assign`` (`assign`): every valid input point joins the fit of its voxel or of a
       neighbouring voxel when it lies within its own threshold, so labels refer to the file.
    4. ``thin`` (`thin`): a second Algorithm 1 on a fine voxel grid of the points left over
       (``thin_voxel_m``), which keeps only cylinders and spheres up to ``thin_max_radius_m``.
    5. ``consolidate`` (`consolidate`): planes seen edge-on (veils of flying pixels) dropped,
       planes split at step edges, small fits absorbed by the bigger ones that explain them,
       strips that are thin posts turned into cylinders, cylinders grown along their axis,
       pieces of one surface merged once more, on the raw points.
    6. ``properties`` (`refit`): fits labelling at least 3 points refitted on their raw points
       and typed, with area, extent, length, height and camera distance.
    7. ``attachment`` (:mod:`afford.geometry.attachment`): ``free_standing`` of each primitive.

    Departures from Algorithm 1 [1]_, each answering a failure measured on generated and
    recorded scenes:

    - *Thresholds that grow with range* instead of one ε and one normal tolerance: the depth
      noise of a structured-light camera grows with the square of the range, so one threshold
      is either too tight far away or too loose near. Without sensor positions (a bare fused
      cloud) the range is the one at which the sensor model shows the noise the data show
      (``noise_from_data``).
    - *Model choice* (`algorithm1._choose`): the best MSAC score does not simply win. A
      curved model must turn visibly (``min_arc_deg``) and loses to a plane that explains its
      inliers nearly as well (``plane_preference``, ``flat_fraction``); a plane winner is
      re-tested against the cylinder or sphere its own inliers may be. Loose far-range
      thresholds otherwise let a plane through the top of a pipe, or a large cylinder on a box
      face, win.
    - *Voxel cloud and assignment*: the paper runs on the segment's points; here Algorithm 1
      runs on a voxel cloud (a scene of 1.5 M points is about 0.3 M voxels) and the labels are
      carried back to every input point afterwards.
    - *The thin pass*: chair legs, handles and rails are a few voxels across, too few for the
      coarse pass; a fine pass on the points left over finds them.
    - *Consolidation*: one surface often comes back as several fits (an occlusion shadow cuts
      a wall, a rail is found as stubs by both passes) and one plane fit can hold both layers
      of a step edge (a door 2 cm proud of its carcass); the paper reports fits as found.
    - *Final refits on the raw points*: the rules read radii and normals, so the models are
      refitted on the raw points they label rather than reported as RANSAC left them; cylinders
      whose points record their sensor are refitted along the sensor rays (a geometric fit reads
      the range noise smeared along a thin cylinder's silhouette as curvature and returns 2 cm
      rails 25-30 % small), thin ones on a support gathered by ray geometry.

    References
    ----------
    .. [1] P. Kaiser, T. Asfour et al., "Validation of Whole-Body Loco-Manipulation
           Affordances for Pushability and Liftability", IEEE-RAS Humanoids 2015
           (Algorithm 1, primitiveExtraction).
    .. [2] R. Schnabel, R. Wahl, R. Klein, "Efficient RANSAC for Point-Cloud Shape
           Detection", Computer Graphics Forum 26(2), 2007 (localised sampling).
    .. [3] P. H. S. Torr, A. Zisserman, "MLESAC: A New Robust Estimator with Application to
           Estimating Image Geometry", CVIU 78(1), 2000 (the MSAC score).
    """
    params = params or ExtractParams()
    if takes_grid(scene, params.path, segments):  # one organised frame: its image grid
        from ..organised import extract_organised

        return extract_organised(scene, params=params, seed=seed, progress=progress)
    with one_thread():  # small products: a second BLAS thread costs more than it saves
        return _points_path(scene, params, seed, segments, progress)


def _points_path(
    scene: Scene,
    params: ExtractParams,
    seed: int,
    segments: np.ndarray | None,
    progress: Progress | None,
) -> Extraction:
    """`extract_primitives` on the points path (its stages 1-7)."""
    clock = _Stages(progress)
    valid_idx = np.flatnonzero(scene.valid)
    raw = scene.points[valid_idx]
    origins = scene.point_origins()  # each point's sensor, when the scene records it
    origins = None if origins is None else origins[valid_idx]
    cams = scene.viewpoints()  # where normals point; the sensors, or a virtual observer
    range_cams = cams if scene.camera_origins_known else None
    up = np.asarray(scene.up, dtype=np.float64)
    labels = np.full(scene.n_points, -1, dtype=np.int32)
    if len(raw) < params.tau_min:
        raise ValueError(f"{len(raw)} valid points, fewer than tau_min = {params.tau_min}")

    with clock.stage("voxel"):
        vox, inverse, counts = voxel_downsample(raw, params.voxel_m)
    noise_field = None  # a bare cloud: the range its noise stands for, read from the data
    if range_cams is None and params.noise_from_data:
        with clock.stage("noise"):
            noise_field = noise_from_data(
                raw, NOISE_MODELS[params.sensor], cell_m=params.noise_cell_m,
                obliquity=params.noise_obliquity, field=True,
            )  # fmt: skip
            z_raw = noise_field(raw)
            z_vox = np.bincount(inverse, weights=z_raw, minlength=len(vox)) / counts
    else:
        z_raw = None
        z_vox = _ranges(vox, range_cams)
    with clock.stage("normals"):
        nrm = voxel_normals(vox, z_vox, cams, params)
    with clock.stage("segments"):
        segs = voxel_segments(vox, inverse, valid_idx, segments, scene.n_points, params)
    with clock.stage("ransac") as report:
        found = coarse_pass(
            vox, nrm.by_shape, nrm.eps_m, nrm.cos_min, segs, params=params, seed=seed,
            report=report,
        )  # fmt: skip
        found = _merge_similar(found, vox, nrm.eps_m, params)
    with clock.stage("assign"):
        z_raw = _ranges(raw, range_cams) if z_raw is None else z_raw
        eps_raw, _ = _thresholds(z_raw, params, floor_m=0.5 * params.voxel_m)
        raw_label = _assign_raw(raw, eps_raw, vox, inverse, found, params.voxel_m)
    if params.thin_pass:
        with clock.stage("thin"):
            thin_ranges = range_cams if noise_field is None else noise_field
            _thin_pass(raw, raw_label, z_raw, cams, thin_ranges, params, seed, found)
    with clock.stage("consolidate"):
        found, raw_label = _consolidate(found, raw, raw_label, eps_raw, range_cams, params)
    with clock.stage("properties"):
        primitives, raw_label, h0 = final_primitives(
            found, raw, raw_label, eps_raw, origins=origins, cams=cams,
            cams_known=scene.camera_origins_known, up=up, params=params,
        )  # fmt: skip
        labels[valid_idx] = raw_label
    if params.attachment and primitives:
        with clock.stage("attachment"):
            att = attachment(
                primitives, raw, raw_label, up, floor_height_m=h0, camera_origins=range_cams
            )
            primitives = [
                p.model_copy(update={"free_standing": bool(free), "attachment": why})
                for p, free, why in zip(primitives, att.free, att.reason, strict=True)
            ]
    clock.timings["extract_total"] = time.perf_counter() - clock.started
    if segments is None:
        seg_out = np.full(scene.n_points, -1, dtype=np.int32)
        seg_out[valid_idx] = segs.of_voxel[inverse]
    else:
        seg_out = np.asarray(segments, dtype=np.int32)
    clock.notify("done", 1.0)
    stats = {"n_voxels": len(vox), "n_segments": len(segs.ids), "floor_height": h0}
    return Extraction(tuple(primitives), labels, seg_out, clock.timings, params, stats)

"""A plane fit made of sticks split back into the sticks.

A handrail on its posts is a fence: thin cylinders (r = 2 cm) whose axes lie in one plane. When
the inlier threshold is as large as their radius, which it is in a fused cloud without sensor
positions (the range is only estimated from the noise, and a 2 cm rail's own curvature reads
as noise), the coarse pass explains the rail and a post, or the rail and all its posts, by one
plane through their axes, and that plane then absorbs the thin cylinders the fine pass found
(on the generated tunnel, bare: a plane of 6 800 to 9 700 points, the rail and one to four
posts; seen with sensor rays the same posts come back one strip each). A single stick is caught
by the strip-to-stick test (`consolidate._stick_not_strip`); an L or a comb is not elongated.

Its footprint in the plane gives it away: it is covered by a few bands no wider than a thin
cylinder, each band's points a compact cross-section (a stick, not a strip of a surface).
Sequential RANSAC of lines in the plane's own 2-D coordinates (band half-width
``thin_max_radius_m``) cuts the points into bands, the longest first; the fit is a fence when
together they hold `FENCE_COVERAGE` of its points and each band passes the stick test, but for
a band too short to be elongated (within a square of four half-widths: the stub of a post below
its rail's band), which stays a plane piece. Then the bands replace the plane (one fit each, the
sticks to become cylinders); a real plane fails at its first band, whose points are a thin
strip. Departure from Algorithm 1, used only without sensor positions (with them, the
thresholds are tight enough that RANSAC returns the sticks).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np

from ..fit import cylinder as cylinder_fit
from ._fits import _Found
from .params import ExtractParams

#: The bands of a fence hold at least this fraction of the plane fit's points.
FENCE_COVERAGE = 0.9
#: At most this many sticks per fence (a rail and its posts; a comb of more is a surface).
MAX_STICKS = 8
#: A stick fills at most this fraction of its band's width (5-95 % spread across the line);
#: a band cut from an area fills about 0.9 of it.
STICK_FILL = 0.7
#: Every band holds at least this fraction of the densest band's points per metre of its length
#: (5-95 % spread along the line): the sticks of a fence are tubes of about one radius seen by
#: the same sensors (the generated tunnel's posts hold 0.55-0.62 of its rail's). The last points
#: of a strip of a pipe, once its first band is cut, are a scrap at 0.09 of it (the 1.5 M bare
#: obstacle cloud), which would come back as a false thin cylinder across the pipe.
STICK_DENSITY = 0.25
#: Bands within this angle of each other, side by side, are one area (`_beside_a_band`), deg.
PARALLEL_DEG = 20.0
#: Line hypotheses per band.
LINE_HYPOTHESES = 200
#: Plane fits with more points than this are surfaces, not fences (a rail at 1 cm voxels holds
#: a few thousand raw points per metre).
MAX_FENCE_POINTS = 60000


def line_bands(
    uv: np.ndarray, half_width_m: float, *, seed: int = 0, sample: int = 4000
) -> list[np.ndarray]:
    """Sequential RANSAC of lines on the (N, 2) in-plane points ``uv``: the indices of each
    band (points within ``half_width_m`` of its line, not in an earlier band), longest-held
    first, until `FENCE_COVERAGE` of the points are taken or `MAX_STICKS` bands are found;
    no bands at all when one band is filled across (more than `STICK_FILL` of its width: an
    area, not a stick). The bands end, short of the coverage, at a band sparser along its line
    than `STICK_DENSITY` of the densest before it (a scrap, not a stick); no bands at all
    either when a band runs alongside an earlier one (`_beside_a_band`). What is left short
    of the coverage, when it is too short for a line (within a square of four half-widths)
    and not that sparse, is one band more (a post's stub).

    Each line joins two remaining points at least four half-widths apart; the line holding
    the most remaining points of a random ``sample`` within the band wins, is refitted to its
    band's points (`_refit_line`), and takes every remaining point within the band.
    """
    rng = np.random.default_rng(seed)
    left = np.arange(len(uv))
    bands: list[np.ndarray] = []
    lines: list[tuple[np.ndarray, np.ndarray]] = []
    densest = 0.0
    while len(left) > (1.0 - FENCE_COVERAGE) * len(uv) and len(bands) < MAX_STICKS:
        p = uv[left if len(left) <= sample else rng.choice(left, sample, replace=False)]
        a = p[rng.integers(len(p), size=LINE_HYPOTHESES)]
        d = p[rng.integers(len(p), size=LINE_HYPOTHESES)] - a
        length = np.linalg.norm(d, axis=1)
        ok = length >= 4.0 * half_width_m
        if not ok.any():
            break
        a, d = a[ok], d[ok] / length[ok, None]
        held = (_line_distance(p, a, d) <= half_width_m).sum(axis=1)
        best = int(np.argmax(held))
        start_point, direction = _refit_line(uv[left], a[best], d[best], half_width_m)
        off = _line_offset(uv[left], start_point, direction)
        inside = np.abs(off) <= half_width_m
        if inside.sum() < 2:
            break
        # a stick is a narrow ridge within its band; a band cut from an area fills it
        lo, hi = np.percentile(off[inside], [5.0, 95.0])
        if hi - lo > STICK_FILL * 2.0 * half_width_m:
            return []
        along = (uv[left[inside]] - start_point) @ direction
        start, end = np.percentile(along, [5.0, 95.0])
        per_m = inside.sum() / max(end - start, 4.0 * half_width_m)
        if per_m < STICK_DENSITY * densest:
            break
        densest = max(densest, per_m)
        if _beside_a_band(uv[left[inside]], direction, lines, half_width_m):
            return []
        lines.append((start_point, direction))
        bands.append(left[inside])
        left = left[~inside]
    # what is left, when too short for a line of its own (within a square of four
    # half-widths) and as dense as a stick: the stub of a post below its rail's band (the
    # generated tunnel, bare: 262 points over 8 cm, 0.39 of its rail's density)
    short = len(left) >= 50 and np.ptp(uv[left], axis=0).max() < 4.0 * half_width_m
    uncovered = len(left) > (1.0 - FENCE_COVERAGE) * len(uv)
    if (
        bands
        and uncovered
        and short
        and len(left) / (4.0 * half_width_m) >= STICK_DENSITY * densest
    ):
        bands.append(left)
    return bands


def _beside_a_band(
    q: np.ndarray, d: np.ndarray, lines: list[tuple[np.ndarray, np.ndarray]], half_width_m: float
) -> bool:
    """Does the band of points ``q`` along unit ``d`` run alongside one of the earlier bands'
    ``lines`` (within `PARALLEL_DEG`, its median point within three half-widths of that line)?

    The sticks of a fence cross or stand apart (a rail on posts, posts a stride apart); two
    bands side by side are one area cut in two (a stair riser 19 cm tall, seen bare: two
    bands of 12 and 8 cm, each thin enough for the ridge test).
    """
    cos_min = np.cos(np.deg2rad(PARALLEL_DEG))
    for a, e in lines:
        if abs(float(d @ e)) >= cos_min:
            if np.median(np.abs(_line_offset(q, a, e))) <= 3.0 * half_width_m:
                return True
    return False


def _refit_line(
    p: np.ndarray, a: np.ndarray, d: np.ndarray, half_width_m: float, *, rounds: int = 2
) -> tuple[np.ndarray, np.ndarray]:
    """The line through ``a`` along unit ``d`` refitted, ``rounds`` times, by total least
    squares (centroid and principal direction) to the points of ``p`` within ``half_width_m``
    of it.

    The line through two sampled points is a few degrees off its stick (the generated tunnel,
    bare, float32: 5.7° off a 0.7 m rail), which smears the rail across its band (5-95 % of
    it over 0.70 of the band's width against 0.44 along the refitted line) and fails the
    ridge test; which two points the draw picks must not decide whether a fence is seen.
    """
    for _ in range(rounds):
        q = p[np.abs(_line_offset(p, a, d)) <= half_width_m]
        if len(q) < 3:
            break
        centre = q.mean(axis=0)
        _, _, vt = np.linalg.svd(q - centre, full_matrices=False)
        a, d = centre, vt[0]
    return a, d


def _line_offset(p: np.ndarray, a: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Signed offsets (N,) of the (N, 2) points ``p`` from the line through ``a`` along unit
    ``d``."""
    return d[0] * (p[:, 1] - a[1]) - d[1] * (p[:, 0] - a[0])


def _line_distance(p: np.ndarray, a: np.ndarray, d: np.ndarray) -> np.ndarray:
    """(L, N) distances of the (N, 2) points ``p`` to the L lines through ``a`` along unit
    ``d``: the 2-D cross product."""
    return np.abs(d[:, 0:1] * (p[None, :, 1] - a[:, 1:2]) - d[:, 1:2] * (p[None, :, 0] - a[:, 0:1]))


def split_fence(
    f: _Found,
    raw: np.ndarray,
    params: ExtractParams,
    is_stick: Callable[[_Found], bool],
) -> list[_Found]:
    """``[f]``, or the sticks of ``f`` when it is a plane fit made of them (see the module).

    ``is_stick`` decides one band (a `_Found` holding its points) and may turn it into a
    cylinder in place (`consolidate._stick_not_strip`); the bands come back as those fits.
    """
    if f.shape != "plane" or not 100 <= len(f.raw) <= MAX_FENCE_POINTS:
        return [f]
    q = raw[f.raw]
    centre = q.mean(axis=0)
    normal = np.asarray(f.params["normal"], dtype=np.float64)
    uv = (q - centre) @ np.stack(cylinder_fit.orthonormal(normal), axis=1)
    bands = line_bands(uv, params.thin_max_radius_m, seed=f.seed)
    if len(bands) < 2 or sum(len(b) for b in bands) < FENCE_COVERAGE * len(q):
        return [f]  # one band is a strip, `_stick_not_strip`'s case
    pieces, sticks = [], 0
    for band in bands:
        piece = replace(f, raw=f.raw[np.sort(band)], voxels=None)
        if len(band) >= 50 and is_stick(piece):
            sticks += 1
        elif np.ptp(uv[band], axis=0).max() >= 4.0 * params.thin_max_radius_m:
            return [f]  # a band as long as a stick must be one
        # else the stub of a post that its rail's band leaves, too short to be elongated: a
        # plane piece, for `_absorb` to give to the post's cylinder
        pieces.append(piece)
    if sticks == 0:
        return [f]
    return pieces

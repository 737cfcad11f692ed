"""Seeds and readers of the files the command line reads besides scenes and rules (issue 16).

Force series (``afford validate --forces``, CSV and JSON), the extract JSON that ``afford
validate``, ``afford oac`` and ``afford rules explain --scene`` read, the validation state file
(``--state``), an OAC document (``afford oac outcome``), expectation files (``afford test``) and
a reachability map (``afford reach query``). Each reader runs the command's own code path
(``args.func(args)`` of the parsed command line, output discarded), so what a mutant reaches is
what the command would do with it; `fuzzlib` wraps them as targets.
"""

from __future__ import annotations

import contextlib
import io
import json
import sys
from collections.abc import Sequence
from functools import cache
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tests" / "validation"))
sys.path.insert(0, str(REPO / "tests" / "expectations"))
from validation_synth import plan, push_series  # noqa: E402

D = (-1.0, 0.0, 0.0)  # the push direction of the extract's plane (its normal is +x)


@cache
def _parser():
    from afford.cli import build_parser

    return build_parser()


def run_cli(argv: Sequence[str]) -> int:
    """Run one command as ``afford.cli.main`` would, but let every exception through (main turns
    a crash into "internal error", exit 1: the fuzzer must see it)."""
    args = _parser().parse_args([str(a) for a in argv])
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        return int(args.func(args) or 0)


# ---------------------------------------------------------------------------------------- seeds
def forces_csv(peak_n: float = 40.0, seed: int = 0, torque: bool = False) -> bytes:
    """A push that gives way at ``peak_n`` (8 s at 50 Hz), CSV ``t,fx,fy,fz[,tx,ty,tz]``."""
    t, f = push_series(peak_n=peak_n, direction=D, duration_s=8.0, rate_hz=50.0, seed=seed)
    cols, head = [t[:, None], f], "t,fx,fy,fz"
    if torque:
        cols.append(0.1 * f[:, ::-1])
        head += ",tx,ty,tz"
    buf = io.StringIO()
    np.savetxt(buf, np.hstack(cols), delimiter=",", header=head, comments="", fmt="%.5g")
    return buf.getvalue().encode()


def forces_json(nested: bool = False) -> bytes:
    t, f = push_series(peak_n=60.0, direction=D, duration_s=8.0, rate_hz=50.0, seed=3)
    cols = {"t": t.round(4).tolist(), **{k: f[:, i].round(4).tolist() for i, k in
            enumerate(("fx", "fy", "fz"))}}  # fmt: skip
    cols["fy"][100] = None  # a dropped sample
    return json.dumps({"forces": cols} if nested else cols).encode()


def extract_doc(robot: bool = False) -> bytes:
    """An ``afford.extract/1`` document: a pushable plane, a cylinder and a sphere."""
    push = plan("1b", 80.0, D)
    push["alternatives"] = [dict(plan("3", 0.02, D))]
    prims = [
        {"id": 4, "type": "plane", "n_points": 900,
         "params": {"rms": 0.002, "normal": [1.0, 0.0, 0.0], "offset": -1.0,
                    "centroid": [1.0, 0.0, 0.5], "extent": [0.3, 0.3], "area": 0.09,
                    "axes": [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], "height": 0.5}},
        {"id": 5, "type": "cylinder", "n_points": 300,
         "params": {"rms": 0.001, "axis": [0.0, 0.0, 1.0], "center": [0.5, 0.5, 0.8],
                    "radius": 0.04, "length": 0.1, "height": 0.8}},
        {"id": 6, "type": "sphere", "n_points": 200,
         "params": {"rms": 0.001, "center": [1.0, 1.0, 0.1], "radius": 0.1, "height": 0.1}},
    ]  # fmt: skip
    hyps = [
        {"id": "push-4", "affordance": "Push", "class": "Manipulation", "primitive": 4,
         "rule": "rules/table1.aff:110", "validation": push},
        {"id": "support-4", "affordance": "Support", "class": "Stabilization", "primitive": 4,
         "validation": plan("1a", 100.0, (0, 0, -1))},
    ]  # fmt: skip
    if robot:  # as `afford extract --robot R --map M` writes it
        grasp = {"position": [1.0, 0.1, 0.6], "approach": [-1.0, 0.0, 0.0],
                 "orientation": [0, 0, 0, 1]}  # fmt: skip
        prims[0]["grasp_points"] = [grasp]
        place = {"x": 0.3, "y": 0.1, "yaw": 0.0, "score": 0.8, "grasp_point": 0, "hand": "right"}
        hyps[0]["placements"] = [place]
    doc = {"schema": "afford.extract/1", "up": [0.0, 0.0, 1.0], "primitives": prims,
           "hypotheses": hyps}  # fmt: skip
    return json.dumps(doc, indent=1).encode()


@cache
def _lifecycle() -> tuple[bytes, bytes]:
    """(state, oac): the state after two validating pushes and an outcome, and the OAC."""
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        root = Path(d)
        ex, st, oac = root / "extract.json", root / "state.json", root / "oac.json"
        ex.write_bytes(extract_doc(robot=True))
        for k in range(2):
            f = root / f"{k}.csv"
            f.write_bytes(forces_csv(40.0 + k, seed=k))
            assert run_cli(["validate", ex, "--hypothesis", "push-4", "--forces", f,
                            "--state", st]) == 0  # fmt: skip
        assert run_cli(["oac", ex, "--hypothesis", "push-4", "--state", st, "-o", oac]) == 0
        assert run_cli(["oac", "outcome", oac, "--success", "--state", st]) == 0
        return st.read_bytes(), oac.read_bytes()


def state_doc() -> bytes:
    return _lifecycle()[0]


def oac_doc() -> bytes:
    return _lifecycle()[1]


@cache
def reach_map(n_orientations: int = 8, seed: int = 0, *, stored: bool = False) -> bytes:
    """A small reachability map as `ReachMap.save` writes it (one hand, 20^3 voxels of 10 cm);
    ``stored``: the same arrays uncompressed (``np.savez``), so that mutations reach the header
    JSON and the arrays rather than the deflate streams."""
    import tempfile

    from afford.geometry.robot import MAP_SCHEMA, ReachGrid, ReachMap, orientation_bins

    grid = ReachGrid((-1.0, -1.0, 0.0), 0.1, (20, 20, 20), orientation_bins(n_orientations))
    rng = np.random.default_rng(seed)
    keys = np.unique(rng.integers(0, n_orientations * 20**3, 400)).astype(np.int64)
    hits = rng.integers(1, 50, len(keys)).astype(np.uint32)
    header = {"schema": MAP_SCHEMA, "robot": "fuzzbot", "hand": "right", "hand_frame": "r_tcp",
              "grid": grid.to_header(), "seed": seed, "n_samples": 1000,
              "n_collision_checks": 10, "n_colliding": 1}  # fmt: skip
    m = ReachMap(grid, keys, hits, header)
    if stored:
        buf = io.BytesIO()
        np.savez(buf, keys=keys, hits=hits, orientations=grid.orientations,
                 header=np.array(json.dumps(header, sort_keys=True)))  # fmt: skip
        return buf.getvalue()
    with tempfile.TemporaryDirectory() as d:
        m.save(Path(d) / "map.npz")
        return (Path(d) / "map.npz").read_bytes()


def reach_header() -> bytes:
    """The JSON header of `reach_map`'s map (mutated alone by `query_map_header`)."""
    import zipfile

    with zipfile.ZipFile(io.BytesIO(reach_map())) as z, z.open("header.npy") as f:
        return str(np.lib.format.read_array(f)).encode()


def expectation_files() -> list[Path]:
    """The shipped expectation files (read in place)."""
    return sorted(
        (REPO / "examples" / "expectations").glob("*.yaml"), key=lambda p: p.stat().st_size
    )


# -------------------------------------------------------------------------------------- readers
def _first_error(*steps) -> None:
    """Run every step; re-raise the first afford error after all ran (crashes propagate)."""
    from afford.errors import AffordError

    first: AffordError | None = None
    for step in steps:
        try:
            step()
        except AffordError as exc:
            first = first or exc
    if first is not None:
        raise first


def validate_forces(path: Path) -> None:
    """``afford validate extract.json --hypothesis push-4 --forces PATH``."""
    run_cli(["validate", path.parent / "extract.json", "--hypothesis", "push-4", "--forces", path])


def read_extract(path: Path) -> None:
    """The extract as ``afford validate``, ``afford oac`` and ``afford rules explain`` read it."""
    forces, state = path.parent / "forces.csv", path.parent / "state.json"
    _first_error(
        lambda: run_cli(["validate", path, "--hypothesis", "push-4", "--forces", forces]),
        lambda: run_cli(["oac", path, "--hypothesis", "push-4", "--state", state]),
        lambda: run_cli(
            ["rules", "explain", REPO / "rules" / "table1.aff", "--scene", path, "--primitive", "4"]
        ),
    )


def read_state(path: Path) -> None:
    """``afford oac`` then ``afford validate --state PATH`` (which rewrites it)."""
    ex, forces = path.parent / "extract.json", path.parent / "forces.csv"
    _first_error(
        lambda: run_cli(["oac", ex, "--hypothesis", "push-4", "--state", path]),
        lambda: run_cli(
            ["validate", ex, "--hypothesis", "push-4", "--forces", forces, "--state", path]
        ),
    )


def oac_outcome(path: Path) -> None:
    """``afford oac outcome PATH --failure --state state.json`` (rewrites both)."""
    run_cli(["oac", "outcome", path, "--failure", "--state", path.parent / "state.json"])


@cache
def _facts():
    from afford.engine import load_rules
    from expect_helpers import RULES, facts

    return facts(ruleset=load_rules(RULES))


def check_expectations(path: Path) -> None:
    """``afford test``'s reading of an expectation file and its checks, against hand-made
    scene facts (a room of seven primitives) instead of an extraction."""
    from afford.expectations import load_expect_file
    from afford.expectations._check import check_file, class_names_ok

    ef = load_expect_file(path)
    facts = _facts()
    class_names_ok(ef, facts.ruleset)
    check_file(ef, lambda: facts)


def query_map(path: Path) -> None:
    """``afford reach query PATH --grasp ...``, free and fixed hand orientation."""
    run_cli(["reach", "query", path, "--grasp", "0.3,0.2,0.9"])
    run_cli(["reach", "query", path, "--grasp", "0.3,0.2,0.9,0,0,0,1", "--top", "3"])


def query_map_header(path: Path) -> None:
    """`query_map` of a map whose header JSON is the file at ``path`` (a zip's CRC would
    reject almost every byte mutation of the header inside a map file)."""
    import zipfile

    with zipfile.ZipFile(io.BytesIO(reach_map())) as z:
        arrays = {n.removesuffix(".npy"): np.lib.format.read_array(z.open(n)) for n in z.namelist()}
    arrays["header"] = np.array(path.read_bytes().decode("utf-8", errors="replace"))
    out = path.parent / "map.npz"
    with open(out, "wb") as fh:
        np.savez(fh, **arrays)
    query_map(out)

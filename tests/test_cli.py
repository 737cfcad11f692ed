"""The ``afford`` command line: help and version, extract outputs, bad input, progress display."""

from __future__ import annotations

import argparse
import io
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from afford import __version__
from afford.cli import build_parser, main
from afford.progress import Progress

AFFORD = Path(sys.executable).with_name("afford")  # the installed console script


def _cloud(n_plane: int = 20_000, n_cyl: int = 8_000, n_nan: int = 5, seed: int = 1) -> np.ndarray:
    """Floor at z = -1.2 m and a horizontal pipe (r = 0.1 m) seen from the origin; NaN rows."""
    rng = np.random.default_rng(seed)
    floor = np.c_[
        rng.uniform(-1, 1, n_plane),
        rng.uniform(1, 3, n_plane),
        -1.2 + rng.normal(0, 0.002, n_plane),
    ]
    th = rng.uniform(0, 2 * np.pi, n_cyl)
    cyl = np.c_[rng.uniform(-0.4, 0.4, n_cyl), 2.0 + 0.1 * np.cos(th), -0.85 + 0.1 * np.sin(th)]
    cyl = cyl[np.cos(th) * -cyl[:, 1] + np.sin(th) * -cyl[:, 2] > 0]
    pts = np.vstack([floor, cyl])[rng.permutation(n_plane + len(cyl))]
    pts[rng.choice(len(pts), n_nan, replace=False)] = np.nan
    return pts


@pytest.fixture(scope="module")
def cloud_path(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("cli") / "plane_pipe.npy"
    np.save(path, _cloud())
    return path


def _run(*args: str) -> subprocess.CompletedProcess:
    cmd = [str(AFFORD)] if AFFORD.exists() else [sys.executable, "-m", "afford"]
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    env.pop("AFFORD_DEBUG", None)
    return subprocess.run([*cmd, *args], capture_output=True, text=True, timeout=300, env=env)


def _commands(parser: argparse.ArgumentParser, prefix: tuple[str, ...] = ()):
    """Every (sub)command path of the parser, e.g. ("extract",), ("rules", "check")."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield (*prefix, name)
                yield from _commands(sub, (*prefix, name))


# -- help and version -------------------------------------------------------------------------
def test_console_script_version():
    proc = _run("--version")
    assert proc.returncode == 0
    assert proc.stdout.strip() == f"afford {__version__}"


def test_help_on_every_command(capsys):
    commands = list(_commands(build_parser()))
    assert ("extract",) in commands and ("demo",) in commands
    for command in [(), *commands]:
        assert main([*command, "--help"]) == 0, command
        out = capsys.readouterr().out
        assert out.startswith("usage: afford"), command


def test_cli_start_up_stays_light():
    code = (
        "import sys, afford.cli; afford.cli.build_parser(); "
        "heavy = ('open3d', 'scipy', 'matplotlib', 'numpy', 'pydantic', 'yaml', 'secrets');"
        "print(sorted(m for m in heavy if m in sys.modules))"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]", "--help and --version must not import the numeric stack"


def test_a_command_imports_no_other_commands_module(tmp_path):
    # `afford rules check FILE` registers its own parser only: `afford demo`'s module and the
    # demo's (numpy, the extraction) stay unimported
    rules = Path(__file__).resolve().parents[1] / "rules" / "whole_body.aff"
    code = (
        "import sys; from afford.cli import main;"
        f"status = main(['rules', 'check', {str(rules)!r}]);"
        "print(status, sorted(m for m in ('afford.cli.demo', 'afford.cli.serve', 'afford.demo',"
        " 'afford.extract') if m in sys.modules))"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split()[-2:] == ["0", "[]"]


def test_rules_check_and_fmt_import_no_numpy(tmp_path):
    # checking is typing and compiling, no evaluation: `afford rules check` starts in about the
    # time of `afford --version` (numpy alone is ~0.1 s of a cold start); a file with errors
    # too (each diagnostic's path: did-you-mean, unit mismatch, division by zero)
    rules = Path(__file__).resolve().parents[1] / "rules"
    bad = tmp_path / "bad.aff"
    bad.write_text(
        "class Affordance\nconst w = 1 m / 0\naffordance A is Affordance {\n"
        "  plane: aera >= 1 m^2 and height > 2 N and min(height, 1 m) < 2 m\n"
        "  validate 1a: push, resistance >= 5 N\n}\n",
        encoding="utf-8",
    )
    code = (
        "import sys; from afford.cli import main;"
        f"a = main(['rules', 'check', {str(rules / 'whole_body.aff')!r}, "
        f"{str(rules / 'table1.aff')!r}]);"
        f"b = main(['rules', 'check', {str(bad)!r}]);"
        f"c = main(['rules', 'fmt', '--check', {str(rules / 'table1.aff')!r}]);"
        "print(a, b, c, 'numpy' in sys.modules)"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert "did you mean `area`" in proc.stdout and "division by zero" in proc.stdout
    assert proc.stdout.split()[-4:] == ["0", "1", "0", "False"]


def test_no_command_prints_usage_and_fails(capsys):
    assert main([]) == 2
    assert "usage: afford" in capsys.readouterr().err


# -- extract ----------------------------------------------------------------------------------
def test_json_to_stdout_is_pure_json_and_labels_cover_every_row(cloud_path, tmp_path):
    labels_path = tmp_path / "labels.npy"
    proc = _run(
        "extract", str(cloud_path), "--json", "-", "--labels", str(labels_path), "--up", "0,0,1"
    )
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)  # nothing but the JSON on stdout
    assert list(doc) == [
        "schema",
        "input",
        "up",
        "up_source",
        "timings_s",
        "primitives",
        "hypotheses",
    ]
    assert doc["schema"] == "afford.extract/1"
    pts = np.load(cloud_path)
    labels = np.load(labels_path)
    assert labels.dtype == np.int32 and labels.shape == (len(pts),) == (doc["input"]["n_points"],)
    assert (labels[np.isnan(pts).any(axis=1)] == -1).all()
    assert {p["type"] for p in doc["primitives"]} >= {"plane", "cylinder"}
    # labels follow the (shuffled) file order: floor rows carry the floor plane's id, pipe rows
    # the cylinder's
    ok = np.isfinite(pts).all(axis=1)
    on_floor = ok & (np.abs(pts[:, 2] + 1.2) < 0.01)
    on_pipe = ok & (np.abs(np.hypot(pts[:, 1] - 2.0, pts[:, 2] + 0.85) - 0.1) < 0.01)
    floor_id = max(
        (p for p in doc["primitives"] if p["type"] == "plane"), key=lambda p: p["n_points"]
    )["id"]
    pipe_id = max(
        (p for p in doc["primitives"] if p["type"] == "cylinder"), key=lambda p: p["n_points"]
    )["id"]
    assert np.mean(labels[on_floor] == floor_id) > 0.95
    assert np.mean(labels[on_pipe] == pipe_id) > 0.9
    assert "Traceback" not in proc.stderr
    # the default --path auto takes the points path for a cloud that is no organised frame, and
    # the JSON says so (no clutter stages on it)
    params = doc["input"]["extract_params"]
    assert (params["path"], params["grid_clutter"]) == ("points", False)


@pytest.fixture(scope="module")
def extracted(cloud_path, tmp_path_factory):
    """One in-process run writing every output."""
    out = tmp_path_factory.mktemp("cli_out")
    files = {
        k: out / n
        for k, n in [
            ("json", "out.json"),
            ("labels", "lab"),
            ("figure", "fig.png"),
            ("segments", "seg.npy"),
        ]
    }
    argv = ["extract", str(cloud_path), "--up", "0,0,1", "--seed", "5", "--voxel", "0.02", "-q"]
    for key, path in files.items():
        argv += [f"--{key}", str(path)]
    code = main(argv)
    return code, files


def test_outputs_written(extracted, cloud_path):
    code, files = extracted
    assert code == 0
    doc = json.loads(files["json"].read_text())
    n = len(np.load(cloud_path))
    assert doc["input"]["n_points"] == n
    labels = np.load(files["labels"])  # exact file name, no .npy appended
    assert labels.shape == (n,) and labels.dtype == np.int32
    assert not Path(str(files["labels"]) + ".npy").exists()
    for p in doc["primitives"]:
        assert int((labels == p["id"]).sum()) == p["n_points"]
    from PIL import Image

    with Image.open(files["figure"]) as img:
        assert img.format == "PNG" and img.width > 600 and img.height > 200
    if files["segments"].exists():  # written when the extraction reports segments
        assert np.load(files["segments"]).shape == (n,)


def test_summary_table_without_json(cloud_path, capsys):
    assert main(["extract", str(cloud_path), "--up", "0,0,1", "-q"]) == 0
    out = capsys.readouterr().out
    assert "plane" in out and "cylinder" in out and "primitives" in out
    assert not out.lstrip().startswith("{")
    # without --rules: our rules (whole_body.aff), and the run says so
    assert out.strip().splitlines()[-1].startswith("rules: the built-in whole_body.aff (")


def test_no_rules_gives_primitives_only(cloud_path, tmp_path, capsys):
    out = tmp_path / "out.json"
    argv = ["extract", str(cloud_path), "--up", "0,0,1", "--no-rules", "--json", str(out)]
    assert main(argv) == 0
    assert "rules:" not in capsys.readouterr().out
    doc = json.loads(out.read_text())
    assert doc["hypotheses"] == [] and "rules" not in doc["input"]
    assert main(["extract", str(cloud_path), "--rules", "x.aff", "--no-rules"]) == 2  # exclusive


def test_json_dash_in_process_keeps_stdout_clean(cloud_path, capsys):
    assert main(["extract", str(cloud_path), "--up", "0,0,1", "--json", "-"]) == 0
    captured = capsys.readouterr()
    doc = json.loads(captured.out)
    assert doc["schema"] == "afford.extract/1"
    assert doc["input"]["rules"].endswith("whole_body.aff") and doc["hypotheses"]
    assert "afford: rules: the built-in whole_body.aff" in captured.err


def test_millimetre_cloud_works_with_scale(cloud_path, tmp_path, capsys):
    mm = tmp_path / "mm.npy"
    np.save(mm, np.load(cloud_path) * 1000.0)
    assert main(["extract", str(mm), "--up", "0,0,1", "--json", "-", "--scale", "0.001", "-q"]) == 0
    doc = json.loads(capsys.readouterr().out)
    radii = [p["params"]["radius"] for p in doc["primitives"] if p["type"] == "cylinder"]
    assert radii and min(abs(r - 0.1) for r in radii) < 0.005


# -- bad input: exit 2, one line naming the file ----------------------------------------------
def _write_bad(kind: str, folder: Path) -> Path:
    if kind == "empty":
        path = folder / "empty.ply"
        path.write_bytes(b"")
    elif kind == "all_nan":
        path = folder / "all_nan.npy"
        np.save(path, np.full((50, 3), np.nan))
    elif kind == "two_points":
        path = folder / "two_points.npy"
        np.save(path, np.array([[0.0, 0.0, 1.0], [0.0, 0.1, 1.0]]))
    elif kind == "corrupt_pcd":
        path = folder / "corrupt.pcd"
        path.write_text(
            "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
            "WIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n0 0 1\n0 1 1\n"
        )
    elif kind == "unknown_extension":
        path = folder / "cloud.xyzrgbq"
        path.write_text("0 0 1\n0 1 1\n1 0 1\n")
    elif kind == "millimetres":
        path = folder / "millimetres.npy"
        np.save(path, _cloud(n_plane=3000, n_cyl=1000) * 1000.0)
    elif kind == "missing":
        path = folder / "missing.ply"
    else:
        raise AssertionError(kind)
    return path


BAD = [
    "empty",
    "all_nan",
    "two_points",
    "corrupt_pcd",
    "unknown_extension",
    "millimetres",
    "missing",
]


@pytest.mark.parametrize("kind", BAD)
def test_bad_input_one_line_exit_2(kind, tmp_path, capsys):
    path = _write_bad(kind, tmp_path)
    assert main(["extract", str(path), "--json", "-"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("afford: error: ")
    assert path.name in lines[0]
    if kind == "millimetres":
        assert "--scale" in lines[0]


def test_bad_input_through_the_console_script(tmp_path):
    path = _write_bad("corrupt_pcd", tmp_path)
    proc = _run("extract", str(path))
    assert proc.returncode == 2
    assert proc.stdout == ""
    assert proc.stderr.strip().splitlines() == [proc.stderr.strip()]
    assert proc.stderr.startswith("afford: error: ") and "corrupt.pcd" in proc.stderr


def test_missing_output_folder_fails_before_the_run(cloud_path, tmp_path, capsys, monkeypatch):
    import afford.extract

    def boom(*args, **kwargs):
        raise AssertionError("extraction must not start")

    monkeypatch.setattr(afford.extract, "run_extract", boom)
    target = tmp_path / "nope" / "labels.npy"
    assert main(["extract", str(cloud_path), "--labels", str(target)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "--labels" in err and str(target.parent) in err


@pytest.mark.parametrize(
    "argv",
    [
        ["--up", "1,2"],
        ["--up", "0,0,0"],
        ["--voxel", "-1"],
        ["--tau-min", "x"],
        ["--scale", "0"],
    ],
)
def test_bad_option_values_exit_2(cloud_path, argv, capsys):
    assert main(["extract", str(cloud_path), *argv]) == 2
    assert "error" in capsys.readouterr().err


def test_inconsistent_tau_exit_2_one_line(cloud_path, capsys):
    assert main(["extract", str(cloud_path), "--tau-min", "500", "--tau-max", "100"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("afford: error: ") and "\n" not in err


def test_keyboard_interrupt_exits_130(cloud_path, monkeypatch, capsys):
    import afford.extract

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(afford.extract, "run_extract", interrupted)
    assert main(["extract", str(cloud_path), "-q"]) == 130
    err = capsys.readouterr().err
    assert "interrupted" in err and "Traceback" not in err


# -- progress display -------------------------------------------------------------------------
def test_progress_line_per_stage_when_not_a_tty():
    buf = io.StringIO()
    with Progress(buf, delay_s=0.0, tty=False, interval_s=0.01) as progress:
        for stage in ("load", "ransac", "ransac", "assign"):
            progress(stage, 0.5)
    lines = buf.getvalue().splitlines()
    assert [line.split()[1] for line in lines[:-1]] == ["load", "ransac", "assign"]
    assert lines[-1].startswith("afford: done in")
    assert "\r" not in buf.getvalue()


def test_progress_redraws_in_place_on_a_tty():
    buf = io.StringIO()
    progress = Progress(buf, delay_s=0.0, tty=True, interval_s=0.01)
    progress("ransac", 0.25)
    progress("ransac", 0.75)
    progress.close()
    text = buf.getvalue()
    assert "\r" in text and "ransac" in text and "%" in text and " s" in text
    assert "\n" not in text  # cleared, no final line without `final`


def test_progress_silent_for_short_runs_and_when_quiet():
    for kwargs in ({"delay_s": 60.0}, {"delay_s": 0.0, "enabled": False}):
        buf = io.StringIO()
        with Progress(buf, tty=False, **kwargs) as progress:
            progress("load", 1.0)
        assert buf.getvalue() == ""


# -- demo -------------------------------------------------------------------------------------
def test_demo_writes_its_outputs(tmp_path, capsys, monkeypatch):
    import functools

    import afford.demo

    # the CLI path as is, on a quarter-size depth image to keep the test fast
    small = functools.partial(afford.demo.run_demo, width=320, height=240)
    monkeypatch.setattr(afford.demo, "run_demo", small)
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out), "--views", "1", "-q"]) == 0
    text = capsys.readouterr().out
    assert "F1" in text
    assert "\nrules: " in text and "whole_body.aff" in text
    for name in (
        "extract.json",
        "labels.npy",
        "primitives.png",
        "recovery.json",
        "scene/scene.yaml",
    ):
        assert (out / name).is_file(), name
    doc = json.loads((out / "extract.json").read_text())
    rec = json.loads((out / "recovery.json").read_text())
    assert doc["schema"] == "afford.extract/1"
    assert np.load(out / "labels.npy").shape == (doc["input"]["n_points"],)
    assert 0.0 <= rec["f1"] <= 1.0 and f"{rec['f1']:.3f}" in text


def test_demo_unknown_scene_exit_2(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path / "d"), "--scene", "moon"]) == 2
    err = capsys.readouterr().err
    assert "moon" in err and "obstacle" in err


def test_no_attachment_skips_the_contact_analysis(cloud_path, tmp_path):
    with_contacts, without = tmp_path / "a.json", tmp_path / "b.json"
    assert main(["extract", str(cloud_path), "--json", str(with_contacts), "-q"]) == 0
    assert main(["extract", str(cloud_path), "--json", str(without), "--no-attachment", "-q"]) == 0
    a, b = json.loads(with_contacts.read_text()), json.loads(without.read_text())
    assert "attachment" in a["timings_s"] and "attachment" not in b["timings_s"]
    assert all(p["params"]["attachment"] for p in a["primitives"])  # each verdict says why
    assert all(
        p["params"]["free_standing"] and not p["params"]["attachment"] for p in b["primitives"]
    )
    assert b["input"]["extract_params"]["attachment"] is False


def _run_console_script(extra_env: dict[str, str]) -> list[str]:
    """What `afford.cli.run` leaves in OPENBLAS_NUM_THREADS, and whether numpy was imported
    before it ran, in a fresh interpreter."""
    code = (
        "import os, sys\n"
        "import afford.cli as cli\n"
        "before = 'numpy' in sys.modules\n"
        "sys.argv = ['afford', '--version']\n"
        "try:\n"
        "    cli.run()\n"
        "except SystemExit:\n"
        "    pass\n"
        "print(before, os.environ.get('OPENBLAS_NUM_THREADS'))\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    out = subprocess.run(
        [sys.executable, "-c", code],
        env={**env, **extra_env},
        capture_output=True,
        text=True,
        check=True,
        cwd=os.path.dirname(__file__),
    )
    return out.stdout.split()[-2:]


def test_console_script_runs_blas_on_one_thread_before_numpy_loads():
    assert _run_console_script({}) == ["False", "1"]


def test_console_script_keeps_the_users_blas_threads():
    assert _run_console_script({"OPENBLAS_NUM_THREADS": "3"}) == ["False", "3"]

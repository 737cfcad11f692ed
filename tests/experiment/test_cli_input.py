"""Bad input to `afford experiment`: one line, exit 2, before anything is simulated."""

from __future__ import annotations

import pytest

pytest.importorskip("mujoco")

from afford.cli import main


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--mass", "box=abc"], "box=abc: the mass must be a number"),
        (["--mass", "box"], "expected NAME=KG"),
        (["--fix", "sofa"], "unknown object 'sofa'"),
        (["--scenario", "pipe", "--mass", "box=60"], "no object 'box' in scenario pipe"),
        (["--seed", "-1"], "--seed"),
        (["--json", "/nonexistent/dir/r.json"], "--json: /nonexistent/dir/r.json"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, args, message):
    rc = main(["experiment", "--out", str(tmp_path / "o"), "-q", *args])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(err) == 1 and message in err[0]
    assert not (tmp_path / "o").exists()

"""Force series readers: CSV and JSON columns; bad series rejected with one clear line."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from afford.validation import ForceSeries, SeriesError, ValidationInputError, read_series
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st


def _csv(tmp_path, text, name="f.csv"):
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def test_csv_with_torques_comments_and_any_column_order(tmp_path):
    p = _csv(
        tmp_path, "# wrist F/T\nfz,t,fx,fy,tx,ty,tz\n3,0.0,1,2,0.1,0.2,0.3\n6,0.001,4,5,1,2,3\n"
    )
    s = read_series(p)
    assert s.t_s.tolist() == [0.0, 0.001]
    assert s.force_n.tolist() == [[1, 2, 3], [4, 5, 6]]
    assert s.torque_nm.tolist() == [[0.1, 0.2, 0.3], [1, 2, 3]]
    assert s.source == str(p)


def test_json_columns_and_nested_forces(tmp_path):
    cols = {"t": [0, 0.5, 1], "fx": [1, None, 3], "fy": [0, 0, 0], "fz": [0, 0, 0]}
    p = tmp_path / "f.json"
    p.write_text(json.dumps({"forces": cols}))
    s = read_series(p)
    assert s.t_s.tolist() == [0.0, 1.0] and s.n_nan == 1
    assert ForceSeries.from_columns(cols).force_n[:, 0].tolist() == [1.0, 3.0]


def test_nan_rows_are_dropped_and_counted(tmp_path):
    rows = "\n".join(f"{i / 1000},{'nan' if i % 4 == 0 else 1},0,0" for i in range(100))
    s = read_series(_csv(tmp_path, "t,fx,fy,fz\n" + rows + "\n"))
    assert len(s) == 75 and s.n_nan == 25
    assert np.isfinite(s.force_n).all()


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "f.csv: empty"),
        ("t,fx,fy\n0,1,2\n", "f.csv:1: missing column 'fz'"),
        ("t,fx,fy,fz,fw\n0,1,2,3,4\n", "f.csv:1: unknown column 'fw'"),
        ("t,fx,fy,fz,tx\n0,1,2,3,4\n", "f.csv:1: column 'ty' missing"),
        ("t,fx,fy,fz\n0,1,2,3\n0.1,1,abc,3\n", "f.csv:3:7: column 'fy': 'abc' is not a number"),
        ("t,fx,fy,fz\n0,1,2,3\n0.1,1,2\n", "f.csv:3: 3 fields, the header has 4"),
        ("t,fx,fy,fz\n0,1,2,3\n0.2,1,2,3\n0.1,1,2,3\n", "f.csv: line 4: time does not increase"),
        ("t,fx,fy,fz\n0,1,2,3\n0,1,2,3\n", "f.csv: line 3: time does not increase"),
        ("t,fx,fy,fz\n0,nan,2,3\n1,,2,3\n2,1,2,3\n", "f.csv: mostly NaN: 2 of 3 rows"),
        ("t,fx,fy,fz\n0,inf,2,3\n", "f.csv: line 2: infinite value"),
        ("t,fx,fy,fz\n", "f.csv: no samples"),
    ],
)
def test_bad_csv_is_one_clear_line(tmp_path, text, message):
    with pytest.raises(SeriesError) as exc:
        read_series(_csv(tmp_path, text))
    msg = str(exc.value)
    assert "\n" not in msg
    assert msg.startswith(str(tmp_path / message))


@pytest.mark.parametrize(
    ("doc", "message"),
    [
        ('{"t": [0, 1], "fx": [1, 2],\n "fy": [0, 0], "fz": [0 0]}', "f.json:2:25: invalid JSON"),
        ('{"t": [0, 1], "fx": [1, "a"], "fy": [0, 0], "fz": [0, 0]}', "field 'fx'[1]: 'a' is not"),
        (
            '{"t": [0, 1], "fx": [1], "fy": [0, 0], "fz": [0, 0]}',
            "field 'fx' has 1 values, 't' has 2",
        ),
        ('{"t": [0, 1], "fx": 3, "fy": [0, 0], "fz": [0, 0]}', "field 'fx': expected a list"),
        ("[1, 2]", "expected an object of columns"),
        ('{"t": [0, 1], "fx": [true, 1], "fy": [0, 0], "fz": [0, 0]}', "'fx'[0]: True is not"),
    ],
)
def test_bad_json_is_one_clear_line(tmp_path, doc, message):
    p = tmp_path / "f.json"
    p.write_text(doc)
    with pytest.raises(SeriesError, match=message.replace("[", r"\[").replace("(", r"\(")):
        read_series(p)


def test_unreadable_files(tmp_path):
    with pytest.raises(SeriesError, match=r"missing\.csv: cannot read"):
        read_series(tmp_path / "missing.csv")
    p = tmp_path / "bin.csv"
    p.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(SeriesError, match=r"bin\.csv: not UTF-8"):
        read_series(p)


_token = st.sampled_from(
    [
        "t",
        "fx",
        "fy",
        "fz",
        "tx",
        "ty",
        "tz",
        ",",
        "\n",
        "0",
        "1.5",
        "-2e3",
        "nan",
        "",
        " ",
        "#",
        "x",
        "inf",
        "1e400",
        '"',
        "{",
        "}",
        "[",
        "]",
        ":",
        "null",
        "0.001",
    ]
)


@settings(
    max_examples=200,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(st.lists(_token, max_size=60), st.sampled_from(["f.csv", "f.json"]))
def test_fuzz_readers_parse_or_raise_our_error(tmp_path, tokens, name):
    p = tmp_path / name
    text = "".join(tokens)
    p.write_text(text, encoding="utf-8")
    try:
        s = read_series(p)
    except ValidationInputError as exc:
        assert str(exc) and "\n" not in str(exc)
        return
    assert len(s) >= 1 and np.isfinite(s.force_n).all() and np.all(np.diff(s.t_s) > 0)


_num = st.one_of(
    st.none(),
    st.booleans(),
    st.text(max_size=3),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-5, 5),
)


@settings(max_examples=150, deadline=None, derandomize=True)
@given(
    st.dictionaries(
        st.sampled_from(["t", "fx", "fy", "fz", "tx", "ty", "tz", "q"]),
        st.one_of(st.lists(_num, max_size=6), _num),
        max_size=8,
    )
)
def test_fuzz_columns_parse_or_raise_our_error(cols):
    try:
        s = ForceSeries.from_columns(cols)
    except ValidationInputError as exc:
        assert str(exc).startswith("<columns>: ")
        return
    assert all(math.isfinite(v) for v in s.t_s)

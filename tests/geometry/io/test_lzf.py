from __future__ import annotations

import struct

import numpy as np
import pytest
from _io_writers import lzf_compress
from afford.geometry.io import LZFError, lzf
from afford.geometry.io import lzf_decompress as decompress
from hypothesis import given, settings
from hypothesis import strategies as st

# liblzf compiled (imagecodecs, with the reference decoder as fallback) and the reference decoder
# alone: both must give the same bytes and the same errors.
DECODERS = [
    pytest.param(decompress, id="liblzf"),
    pytest.param(lzf.lzf_decompress_reference, id="reference"),
]


@pytest.fixture(params=DECODERS)
def lzf_decompress(request):
    return request.param


def test_the_compiled_decoder_is_installed():
    # imagecodecs is a dependency (pyproject.toml): without it PCD frames load 20-40x slower.
    assert lzf._liblzf_decode() is not None


def test_literal_and_back_references(lzf_decompress):
    # literal "abc", then a reference of length 9 at distance 3 (overlapping: a repeated pattern),
    # then a run of one byte (distance 1), then a long reference (length byte follows).
    stream = bytes([2]) + b"abc" + bytes([(7 << 5) | 0, 9 - 2 - 7, 2])
    stream += bytes([0]) + b"z" + bytes([(4 << 5) | 0, 0])  # 6 x "z"
    out = lzf_decompress(stream, 3 + 9 + 1 + 6)
    assert bytes(out) == b"abc" + b"abcabcabc" + b"z" + b"z" * 6


def test_non_overlapping_reference(lzf_decompress):
    stream = bytes([7]) + b"01234567" + bytes([(3 << 5) | 0, 7])  # length 5 from 8 back
    assert bytes(lzf_decompress(stream, 13)) == b"01234567" + b"01234"


@settings(max_examples=60, deadline=None)
@given(st.binary(max_size=3000), st.integers(1, 40))
def test_round_trip(data, reps):
    data = data + data[: len(data) // 2] * (reps % 5) + b"\x00" * reps  # some repetition
    comp = lzf_compress(data)
    assert bytes(decompress(comp, len(data))) == data
    assert bytes(lzf.lzf_decompress_reference(comp, len(data))) == data


@settings(max_examples=200, deadline=None)
@given(st.binary(min_size=1, max_size=400), st.integers(0, 2000))
def test_both_decoders_agree_on_arbitrary_streams(stream, size):
    # random bytes are mostly corrupt streams: same bytes when valid, an LZFError otherwise
    outcomes = []
    for decode in (decompress, lzf.lzf_decompress_reference):
        try:
            outcomes.append(bytes(decode(stream, size)))
        except LZFError as exc:
            outcomes.append(str(exc))
    assert outcomes[0] == outcomes[1]


def test_round_trip_float_columns(lzf_decompress):
    rng = np.random.default_rng(1)
    x = rng.normal(size=20000).astype(np.float32)
    x[rng.random(x.size) < 0.3] = np.nan
    raw = x.tobytes() + np.zeros(5000, np.uint32).tobytes()
    assert bytes(lzf_decompress(lzf_compress(raw), len(raw))) == raw


@pytest.mark.parametrize(
    ("stream", "size", "match"),
    [
        (bytes([5]) + b"abc", 6, "truncated"),  # literal run cut short
        (bytes([0]) + b"a" + bytes([(7 << 5)]), 20, "truncated"),  # no length byte
        (bytes([0]) + b"a" + bytes([(1 << 5)]), 4, "truncated"),  # no offset byte
        (bytes([0]) + b"a" + bytes([(1 << 5), 5]), 4, "before the start"),
        (bytes([2]) + b"abc", 5, "says 5"),  # output shorter than announced
        (bytes([2]) + b"abc", 2, "overflows"),
    ],
)
def test_corrupt_streams(stream, size, match, lzf_decompress):
    with pytest.raises(LZFError, match=match):
        lzf_decompress(stream, size)


@pytest.mark.scenes
def test_real_pcd_block(scene_path, lzf_decompress):
    blob = (scene_path("mosd_learn0") / "learn0.pcd").read_bytes()
    start = blob.index(b"DATA binary_compressed\n") + len(b"DATA binary_compressed\n")
    comp, raw = struct.unpack_from("<II", blob, start)
    out = lzf_decompress(memoryview(blob)[start + 8 : start + 8 + comp], raw)
    assert len(out) == raw == 307200 * 20
    x = np.frombuffer(out, dtype="<f4", count=307200, offset=307200 * 4)  # label, then x
    assert int(np.isfinite(x).sum()) == 182292  # manifest stats.valid_points

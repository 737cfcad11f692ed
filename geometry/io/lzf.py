"""LZF decompression (the codec of PCD ``DATA binary_compressed``).

PCL compresses with liblzf. :func:`lzf_decompress` decodes with liblzf's own decoder as the
``imagecodecs`` wheel ships it (~15 ms for a 640x480 frame); a stream it refuses, or a machine
without it, is decoded by this module's token-by-token reference decoder in pure Python
(0.3-0.6 s per frame), whose error says where the stream broke. Both follow ``lzf_d.c`` [1]_
and give the same bytes for every valid stream (``tests/geometry/io/test_lzf.py`` checks
both). The stream is a sequence of tokens, each led by a control byte ``c``:

* ``c < 32``: a literal run of ``c + 1`` bytes follows;
* otherwise a back reference: length ``(c >> 5) + 2`` (when ``c >> 5 == 7`` one more byte is added
  to the length), offset ``((c & 0x1f) << 8) + next_byte + 1`` bytes back from the output end.

The reference decoder copies literal runs and non-overlapping back references as slices; an
overlapping reference (offset shorter than the length: a repeated byte or pattern) is expanded by
repeating its period, so no byte is copied one at a time. No numpy formulation beat it: the
token boundaries form one sequential chain (a walk started mid-stream joins it within 512 bytes
only half the time), and byte-level pointer jumping over the back references needs ~19 passes
over ~5 MB on a PCD frame (chains of copies of copies run deeper than 2^18), 1.2-1.6 s.

References
----------
.. [1] M. Lehmann, liblzf 3.6, ``lzf_d.c`` (the reference decoder).
"""

from __future__ import annotations

from afford.errors import AffordError

__all__ = ["MAX_RATIO", "LZFError", "lzf_decompress", "lzf_decompress_reference"]

MAX_RATIO = 88
"""Largest expansion of an LZF stream: a 3-byte back reference yields at most 264 bytes."""


class LZFError(AffordError):
    """A corrupt or truncated LZF stream; the message says where it broke."""


def lzf_decompress(data: bytes | bytearray | memoryview, expected_size: int) -> bytearray:
    """Decompress one LZF stream.

    Parameters
    ----------
    data : bytes-like
        The compressed stream (exactly the compressed bytes, no header).
    expected_size : int, >= 0
        Size of the decompressed data in bytes (PCD stores it in its header); the output must
        have exactly this size.

    Returns
    -------
    bytearray
        The decompressed bytes, ``len == expected_size``.

    Raises
    ------
    LZFError
        When the stream ends inside a token, a back reference points before the start of the
        output, or the output size differs from ``expected_size``.
    """
    src = bytes(data)
    n_in = len(src)
    if not 0 <= expected_size <= MAX_RATIO * n_in:  # refused before allocating the output
        raise LZFError(
            f"{n_in} compressed bytes cannot expand to {expected_size} (LZF expands at most "
            f"{MAX_RATIO}x)"
        )
    decode = _liblzf_decode()
    if decode is not None and expected_size > 0:
        try:
            out = decode(src, out=expected_size)
        except Exception:  # any refusal (LzfError, ...): the reference decoder says where
            out = None
        if out is not None and len(out) == expected_size:
            return bytearray(out)
    return lzf_decompress_reference(src, expected_size)


def _liblzf_decode():
    """imagecodecs' ``lzf_decode`` (liblzf compiled), or None when imagecodecs is missing."""
    try:
        from imagecodecs import lzf_decode
    except ImportError:
        return None
    return lzf_decode


def lzf_decompress_reference(data: bytes | bytearray | memoryview, expected_size: int) -> bytearray:
    """:func:`lzf_decompress` token by token in pure Python, liblzf's ``lzf_decompress``
    transcribed; raises :class:`LZFError` saying where a corrupt stream broke."""
    src = bytes(data)
    n_in = len(src)
    if not 0 <= expected_size <= MAX_RATIO * n_in:
        raise LZFError(
            f"{n_in} compressed bytes cannot expand to {expected_size} (LZF expands at most "
            f"{MAX_RATIO}x)"
        )
    out = bytearray(expected_size)
    ip = 0
    op = 0
    while ip < n_in:
        ctrl = src[ip]
        ip += 1
        if ctrl < 32:  # literal run
            run = ctrl + 1
            end = op + run
            if ip + run > n_in:
                raise LZFError(f"literal run of {run} bytes at input offset {ip - 1} is truncated")
            if end > expected_size:
                raise LZFError(f"output overflows the expected {expected_size} bytes")
            out[op:end] = src[ip : ip + run]
            ip += run
            op = end
            continue
        length = ctrl >> 5
        if length == 7:
            if ip >= n_in:
                raise LZFError(f"back reference at input offset {ip - 1} is truncated")
            length += src[ip]
            ip += 1
        if ip >= n_in:
            raise LZFError(f"back reference at input offset {ip - 1} is truncated")
        dist = ((ctrl & 0x1F) << 8) + src[ip] + 1
        ip += 1
        length += 2
        ref = op - dist
        if ref < 0:
            raise LZFError(f"back reference before the start of the output at input offset {ip}")
        end = op + length
        if end > expected_size:
            raise LZFError(f"output overflows the expected {expected_size} bytes")
        if dist >= length:  # no overlap: one slice copy
            out[op:end] = out[ref : ref + length]
        elif dist == 1:  # a run of one byte
            out[op:end] = bytes((out[ref],)) * length
        else:  # repeating pattern of period `dist`
            pattern = bytes(out[ref:op])
            reps = length // dist + 1
            out[op:end] = (pattern * reps)[:length]
        op = end
    if op != expected_size:
        raise LZFError(f"decompressed {op} bytes, the header says {expected_size}")
    return out

"""numpy's OpenBLAS on one thread while a block of small products runs.

The points path multiplies small matrices thousands of times (3-vectors against a few thousand
points, 5 × 5 systems, SVDs of N × 3): OpenBLAS hands some of these to a second thread, whose
start-up and busy wait cost more than the product, and on a loaded 2-core machine the two
threads compete with each other and with the OpenMP normals for the cores. `one_thread` sets
the thread count of the OpenBLAS numpy loaded to 1 for a ``with`` block (restoring it after),
through the library's own ``openblas_set_num_threads``, as threadpoolctl does. Where numpy's
BLAS is not an OpenBLAS this module can find (another platform, another BLAS), it does nothing.
Results do not depend on it: OpenBLAS splits a product between threads by blocks of the output,
not of the sums (the hashes of ``bench/output_hashes.py`` are the same either way).
"""

from __future__ import annotations

import ctypes
import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager

__all__ = ["one_thread"]

#: (get, set) symbol pairs of OpenBLAS builds: numpy's wheels (64-bit ints, prefixed), plain.
_SYMBOLS = (
    ("scipy_openblas_get_num_threads64_", "scipy_openblas_set_num_threads64_"),
    ("openblas_get_num_threads64_", "openblas_set_num_threads64_"),
    ("openblas_get_num_threads", "openblas_set_num_threads"),
)
_FOUND: list[tuple[Callable[[], int], Callable[[int], None]] | None] = []


def _numpy_openblas() -> tuple[Callable[[], int], Callable[[int], None]] | None:
    """The (get, set) thread-count functions of the OpenBLAS numpy loaded, or None."""
    import numpy as np

    folder = os.path.dirname(np.__file__) + ".libs"  # where numpy's wheels keep it
    try:
        names = sorted(f for f in os.listdir(folder) if "openblas" in f)
    except OSError:
        return None
    for name in names:
        try:
            lib = ctypes.CDLL(os.path.join(folder, name))  # already loaded: the same handle
        except OSError:
            continue
        for get_name, set_name in _SYMBOLS:
            get, set_ = getattr(lib, get_name, None), getattr(lib, set_name, None)
            if get is not None and set_ is not None:
                get.restype, get.argtypes = ctypes.c_int, []
                set_.restype, set_.argtypes = None, [ctypes.c_int]
                return get, set_
    return None


@contextmanager
def one_thread() -> Iterator[None]:
    """numpy's OpenBLAS on one thread inside the block, its thread count restored after."""
    if not _FOUND:
        _FOUND.append(_numpy_openblas())
    found = _FOUND[0]
    if found is None:
        yield
        return
    get, set_ = found
    before = int(get())
    if before == 1:
        yield
        return
    set_(1)
    try:
        yield
    finally:
        set_(before)

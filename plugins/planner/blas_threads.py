"""Limit the OpenBLAS thread pools that numpy and scipy bring, for a block of code.

What it is: :func:`blas_threads`, a context manager that sets the thread count of every
``libscipy_openblas`` found beside numpy and scipy (the wheels from PyPI bundle one each) and
restores it afterwards. The steady-state diffusion solver factorises thousands of small dense
blocks; with several BLAS threads each call pays for waking them, and on a machine whose
cores are already busy (the simulator, a sweep's other workers) the threads thrash: measured
on 2 cores (bench/bench_planner.py) one 400 x 400 query took 1.9 s with the default threads and
0.32 s with one. What it is not: a general thread-pool manager (threadpoolctl does that for
every BLAS vendor; this covers the bundled OpenBLAS and is a no-op when it is absent, e.g. a
numpy built against MKL or Accelerate).
"""

from __future__ import annotations

import ctypes
import functools
import glob
import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import numpy as np


@functools.cache
def _openblas_controls() -> tuple[tuple[Callable[[], int], Callable[[int], None]], ...]:
    """(get, set) thread-count functions of the bundled OpenBLAS libraries (may be none)."""
    import scipy

    found = []
    for mod, suffix in ((np, "64_"), (scipy, "")):
        pattern = os.path.dirname(mod.__file__) + ".libs/libscipy_openblas*.so"
        for path in sorted(glob.glob(pattern)):
            try:
                lib = ctypes.CDLL(path)
            except OSError:
                continue
            get = getattr(lib, f"scipy_openblas_get_num_threads{suffix}", None)
            put = getattr(lib, f"scipy_openblas_set_num_threads{suffix}", None)
            if get is not None and put is not None:
                get.restype = ctypes.c_int
                put.argtypes = [ctypes.c_int]
                found.append((get, put))
    return tuple(found)


@contextmanager
def blas_threads(n: int | None) -> Iterator[None]:
    """Run the block with ``n`` OpenBLAS threads (None: leave them as they are)."""
    controls = _openblas_controls() if n is not None else ()
    before = [get() for get, _ in controls]
    try:
        for _, put in controls:
            put(int(n))  # type: ignore[arg-type]
        yield
    finally:
        for (_, put), old in zip(controls, before, strict=True):
            put(old)


__all__ = ["blas_threads"]

"""blas_threads pins the bundled OpenBLAS thread count inside a block and restores it."""

from __future__ import annotations

import numpy as np
from ace_bt_plugins.planner import blas_threads as bt
from ace_bt_plugins.planner.diffusion_nd import NestedDissection


def _counts() -> list[int]:
    return [get() for get, _ in bt._openblas_controls()]


def test_the_count_is_set_inside_and_restored_after() -> None:
    assert bt._openblas_controls(), "numpy's and scipy's PyPI wheels bundle OpenBLAS"
    before = _counts()
    with bt.blas_threads(1):
        assert all(n == 1 for n in _counts())
    assert _counts() == before
    with bt.blas_threads(None):  # None leaves the pools alone
        assert _counts() == before


def test_restored_when_the_block_raises() -> None:
    before = _counts()
    try:
        with bt.blas_threads(1):
            raise RuntimeError("inside")
    except RuntimeError:
        pass
    assert _counts() == before


def test_the_solver_gives_the_same_field_with_any_thread_count() -> None:
    free = np.ones((40, 40), bool)
    free[10:30, 18:20] = False
    one = NestedDissection(free, 0.01, threads=1).solve((20, 2))
    default = NestedDissection(free, 0.01, threads=None).solve((20, 2))
    np.testing.assert_allclose(one, default, rtol=1e-12, atol=0.0)

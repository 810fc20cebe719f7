"""Properties of the ACE rule's vectorised parts (hypothesis)."""

from __future__ import annotations

import numpy as np
from ace_bt_plugins.traversability.ace_core import (
    AceRule,
    _band,
    _components,
    classify_scan,
    condition_a,
)
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components


@settings(max_examples=80, deadline=None)
@given(
    n=st.integers(1, 60),
    k=st.integers(1, 6),
    seed=st.integers(0, 10_000),
)
def test_components_match_scipy(n, k, seed) -> None:
    rng = np.random.default_rng(seed)
    m = rng.integers(0, 2 * n)
    src = rng.integers(0, n, m)
    dst = np.clip(src + rng.integers(-k, k + 1, m), 0, n - 1)
    ncomp, label = _components(n, src, dst)
    ref_n, ref = connected_components(
        coo_matrix((np.ones(m), (src, dst)), shape=(n, n)), directed=False
    )
    assert ncomp == ref_n
    # Same partition: labels map one to one.
    pairs = set(zip(label.tolist(), ref.tolist(), strict=True))
    assert len(pairs) == ncomp


@settings(max_examples=40, deadline=None)
@given(n=st.integers(1, 30), m=st.integers(1, 30), lo=st.integers(-6, 0), hi=st.integers(0, 6))
def test_band_is_the_padded_window(n, m, lo, hi) -> None:
    pts = np.arange(m * 3, dtype=float).reshape(m, 3)
    band = _band(pts, n, lo, hi)
    for i in range(n):
        for j, d in enumerate(range(lo, hi + 1)):
            want = pts[i + d] if 0 <= i + d < m else np.full(3, np.nan)
            np.testing.assert_array_equal(band[i, :, j], want)


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    rule=st.sampled_from(["components", "paper"]),
    nan_share=st.floats(0.0, 0.5),
)
def test_condition_a_always_holds_and_nan_rows_never(seed, rule, nan_share) -> None:
    rng = np.random.default_rng(seed)
    n = 80
    y = np.arange(n) * 0.013

    def scan(x: float) -> np.ndarray:
        pts = np.stack([np.full(n, x), y, rng.normal(0.0, 0.04, n)], axis=1)
        pts[rng.random(n) < nan_share] = np.nan
        return pts

    r = AceRule(rule=rule)
    prev = scan(0.0)
    prev_t = classify_scan(prev, None, None, r)
    cur = scan(0.05)
    out = classify_scan(cur, prev, prev_t, r)
    assert out[condition_a(cur, r)].all()
    assert not out[np.isnan(cur).any(axis=1)].any()

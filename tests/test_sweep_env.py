"""The environment an episode's child process runs in (ace_bt.sweep.episode_env)."""

from __future__ import annotations

from ace_bt.sweep import episode_env


def test_episode_children_get_one_blas_thread_unless_the_user_chose():
    env = episode_env({"PATH": "/bin", "MKL_NUM_THREADS": "4"})
    assert env["OMP_NUM_THREADS"] == "1"
    assert env["OPENBLAS_NUM_THREADS"] == "1"
    assert env["MKL_NUM_THREADS"] == "4"  # the user's setting stands
    assert env["PATH"] == "/bin"


def test_pool_and_dask_parents_give_the_same_child_environment():
    """A Dask LocalCluster's nanny writes OMP/OPENBLAS/MKL_NUM_THREADS=1 into the process that
    starts it; a pool sweep's process has none of them. Their episodes must run alike."""
    pool_parent = {"PATH": "/bin"}
    dask_parent = {"PATH": "/bin", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
                   "MKL_NUM_THREADS": "1"}  # fmt: skip
    assert episode_env(pool_parent) == episode_env(dask_parent)


def test_a_dask_nannys_malloc_trimming_does_not_reach_episodes():
    """The nanny's MALLOC_TRIM_THRESHOLD_=65536 made episodes a third slower under Dask than
    under the pool (bench_throughput: 41.9 vs 30.7 s per episode)."""
    pool_parent = {"PATH": "/bin"}
    dask_worker = {"PATH": "/bin", "MALLOC_TRIM_THRESHOLD_": "65536", "OMP_NUM_THREADS": "1"}
    assert "MALLOC_TRIM_THRESHOLD_" not in episode_env(dask_worker)
    assert episode_env(dask_worker) == episode_env(pool_parent)


def test_the_callers_mapping_is_not_changed():
    parent = {"PATH": "/bin"}
    episode_env(parent)
    assert parent == {"PATH": "/bin"}

"""Unsteady diffusion (ALGORITHMS §10): update, convergence, steady state, underflow, segments."""

from __future__ import annotations

import numpy as np
import pytest
from ace_bt_plugins.planner.diffusion import Diffusion, DiffusionParams
from ace_bt_plugins.planner.diffusion_core import (
    _diffuse_log,
    ascend,
    check_gamma,
    diffuse,
    segments,
    steady_state,
)

from ace_bt.errors import NoPathFound
from ace_bt.grid import OccupancyGrid
from ace_bt.gridops import inflate, line_of_sight
from ace_bt.messages import FusedGrid
from ace_bt.stages import StageContext


def _free(shape=(30, 40)):
    free = np.ones(shape, bool)
    free[5:25, 18:21] = False  # a wall with gaps above and below
    return free


def test_one_update_matches_the_formula():
    free = np.ones((5, 5), bool)
    free[0, 0] = False
    lu = diffuse(free, (2, 2), 1, 0.02)
    u = np.exp(lu)
    assert u[2, 2] == 1.0
    assert np.isclose(u[1, 1], 1 / 9)  # (Σ neighbours + u)/(1+M) − γu with u = 0
    u2 = np.exp(diffuse(free, (2, 2), 2, 0.02))
    # second step at (1, 2): the goal holds 1; (1,1), (1,3), (2,1), (2,3) and itself 1/9
    expect = (1 + 4 / 9 + 1 / 9) / 9 - 0.02 * (1 / 9)
    assert np.isclose(u2[1, 2], expect)
    assert u2[0, 0] == 0.0


def test_four_neighbour_variant_and_gamma_bounds():
    lu = diffuse(np.ones((5, 5), bool), (2, 2), 1, 0.0, neighbours=4)
    u = np.exp(lu)
    assert np.isclose(u[1, 2], 0.2) and u[1, 1] == 0.0
    with pytest.raises(ValueError):
        check_gamma(0.1, 8)
    with pytest.raises(ValueError):
        DiffusionParams(mode="fast")


def test_log_space_kernel_equals_the_linear_one():
    free = _free()
    lin = diffuse(free, (15, 5), 60, 0.01)
    part = diffuse(free, (15, 5), 20, 0.01)
    rest = _diffuse_log(free, (15, 5), 40, 0.01, 8, part)
    ok = np.isfinite(lin)
    assert np.array_equal(ok, np.isfinite(rest))
    assert np.allclose(lin[ok], rest[ok], atol=1e-9)


def test_no_underflow_far_from_the_goal():
    free = np.ones((3, 1200), bool)  # a long corridor: far values are below float64's range
    lu = diffuse(free, (1, 0), 1300, 0.0)
    assert np.isfinite(lu[1, 1199]) and lu[1, 1199] < -800  # e^-800 underflows float64
    path = ascend(lu, (1, 1199), (1, 0), free)
    assert path is not None and len(path) == 1200


def test_iterations_converge_to_the_steady_state_and_give_the_same_path():
    free = _free()
    goal, start = (15, 3), (12, 36)
    steady = steady_state(free, goal, 0.01)
    prev = None
    for k in (100, 400, 3000):
        lu = diffuse(free, goal, k, 0.01)
        err = np.nanmax(np.abs(np.exp(lu) - np.exp(steady)))
        if prev is not None:
            assert err < prev
        prev = err
    assert prev < 1e-12
    p_unsteady = ascend(lu, start, goal, free)
    p_steady = ascend(steady, start, goal, free)
    assert p_unsteady is not None
    assert np.array_equal(p_unsteady, p_steady)


def test_ascent_climbs_and_avoids_obstacles():
    free = _free()
    lu = steady_state(free, (15, 3), 0.01)
    path = ascend(lu, (15, 36), (15, 3), free)
    assert tuple(path[0]) == (15, 36) and tuple(path[-1]) == (15, 3)
    assert free[path[:, 0], path[:, 1]].all()
    vals = lu[path[:, 0], path[:, 1]]
    assert np.all(np.diff(vals) > 0)


@pytest.mark.parametrize("mode", ["deviation", "shortest"])
def test_segment_modes_are_collision_free(mode):
    free = _free()
    blocked = ~free
    lu = steady_state(free, (15, 3), 0.0)
    cells = ascend(lu, (15, 36), (15, 3), free)
    seg = segments(cells, blocked, tol=1.0, min_len=2.0, mode=mode)
    assert np.array_equal(seg[0], cells[0]) and np.array_equal(seg[-1], cells[-1])
    assert line_of_sight(blocked, seg[:-1], seg[1:]).all()
    assert len(seg) < len(cells)


def test_shortest_mode_is_no_longer_than_minimal_deviation():
    free = _free()
    lu = steady_state(free, (15, 3), 0.0)
    cells = ascend(lu, (15, 36), (15, 3), free)
    dev = segments(cells, ~free, 0.5, 1.0, "deviation")
    sho = segments(cells, ~free, 0.5, 1.0, "shortest")

    def length(p):
        return np.linalg.norm(np.diff(p, axis=0), axis=1).sum()

    assert length(sho) <= length(dev) + 1e-9
    assert len(sho) <= len(dev)


@pytest.mark.parametrize("mode", ["unsteady", "steady"])
def test_plugin_plans_around_a_wall(mode):
    p = np.zeros((60, 80), np.float32)
    p[10:50, 38:41] = 1.0
    grid = OccupancyGrid((0.0, 0.0), 0.1, p)
    pl = Diffusion(DiffusionParams(mode=mode), StageContext(rng=np.random.default_rng(0)))
    path = pl.plan(FusedGrid(0.0, grid, None), None, (1.0, 3.0), (7.0, 3.0))
    infl = inflate(p >= 0.65, 0.45, 0.1)
    rc = grid.world_to_cell(path.waypoints).astype(float)
    assert line_of_sight(infl, rc[:-1], rc[1:]).all()
    assert np.allclose(path.waypoints[0], (1.0, 3.0)) and np.allclose(
        path.waypoints[-1], (7.0, 3.0)
    )
    assert 6.0 < path.length < 12.0


def test_a_long_detour_gives_no_path_within_max_work():
    """A walled-in serpentine 10 m × 10 m maze: the goal lies 8 m away, ~45 m round the walls.
    With a budget too small for the detour's updates the query fails (no_path) instead of
    iterating on; with the default budget the same query succeeds."""
    p = np.zeros((100, 100), np.float32)
    p[[0, -1], :] = p[:, [0, -1]] = 1.0
    for k, c in enumerate(range(15, 90, 15)):
        rows = slice(0, 82) if k % 2 == 0 else slice(18, 100)
        p[rows, c : c + 2] = 1.0
    grid = OccupancyGrid((0.0, 0.0), 0.1, p)
    ctx = StageContext(rng=np.random.default_rng(0))
    start, goal = (0.8, 5.0), (9.2, 5.0)
    path = Diffusion(DiffusionParams(), ctx).plan(FusedGrid(0.0, grid, None), None, start, goal)
    assert path.length > 40.0
    tight = Diffusion(DiffusionParams(max_work=100 * 100 * 150.0), ctx)
    with pytest.raises(NoPathFound, match="max_work"):
        tight.plan(FusedGrid(0.0, grid, None), None, start, goal)
    assert 0 < tight.last_iterations <= 150  # (the window is larger than the maze)
    with pytest.raises(ValueError):
        DiffusionParams(max_work=0.0)


def _dirichlet_reference(free, goal, gamma):
    """The steady state as a Dirichlet system over the goal's component (spsolve)."""
    from scipy import ndimage, sparse
    from scipy.sparse.linalg import spsolve

    lab, _ = ndimage.label(free, structure=np.ones((3, 3), bool))
    unknown = lab == lab[goal]
    unknown[goal] = False
    idx = -np.ones(free.shape, np.int64)
    n = int(unknown.sum())
    idx[unknown] = np.arange(n)
    a = sparse.lil_matrix((n, n))
    rhs = np.zeros(n)
    for r, c in zip(*np.nonzero(unknown), strict=True):
        a[idx[r, c], idx[r, c]] = 8 + 9 * gamma
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                vr, vc = r + dr, c + dc
                if (dr or dc) and 0 <= vr < free.shape[0] and 0 <= vc < free.shape[1]:
                    if (vr, vc) == goal:
                        rhs[idx[r, c]] += 1.0
                    elif idx[vr, vc] >= 0:
                        a[idx[r, c], idx[vr, vc]] = -1.0
    out = np.full(free.shape, -np.inf)
    out[goal] = 0.0
    with np.errstate(divide="ignore"):
        out[unknown] = np.log(spsolve(a.tocsc(), rhs))
    return out


@pytest.mark.parametrize("method", ["fronts", "superlu"])
def test_steady_state_equals_the_dirichlet_solve_and_gives_its_path(method):
    free = _free()
    free[0:3, 30:33] = False
    free[1, 31] = True  # an isolated pocket: never reached
    for goal, start in (((15, 3), (12, 36)), ((2, 38), (27, 2))):
        ref = _dirichlet_reference(free, goal, 0.01)
        lu = steady_state(free, goal, 0.01, method=method)
        ok = np.isfinite(ref)
        assert np.array_equal(ok, np.isfinite(lu)) and not ok[1, 31]
        assert np.max(np.abs(lu[ok] - ref[ok])) < 1e-10
        assert np.array_equal(ascend(lu, start, goal, free), ascend(ref, start, goal, free))


@pytest.mark.parametrize("method", ["fronts", "superlu"])
def test_steady_state_far_field_is_relatively_accurate(method):
    # 1-D corridor, M = 4: (4 + 5γ)u_r = u_{r-1} + u_{r+1}, u = 0 beyond the end (cell N):
    # u_r = sinh(κ(N − r)) / sinh(κN) with cosh κ = (4 + 5γ)/2; u_199 ≈ e^-260
    gamma, n = 0.01, 200
    lu = steady_state(np.ones((1, n), bool), (0, 0), gamma, neighbours=4, method=method)
    kappa = np.arccosh((4 + 5 * gamma) / 2)
    m = n - np.arange(n)

    def log_sinh(z):
        return z + np.log1p(-np.exp(-2 * z)) - np.log(2)

    exact = log_sinh(kappa * m) - log_sinh(kappa * n)
    assert exact[-1] < -250
    assert np.max(np.abs(lu[0] - exact)) < 1e-9


def test_solver_is_reused_across_goals():
    from ace_bt_plugins.planner.diffusion_core import SteadyStateSolver, nested_dissection

    order = nested_dissection(13, 29)
    assert np.array_equal(np.sort(order), np.arange(13 * 29))
    free = _free()
    solver = SteadyStateSolver(free, 0.02)
    assert solver.matches(free, 0.02, 8) and not solver.matches(free, 0.01, 8)
    for goal in ((15, 3), (0, 39), (29, 20)):
        assert np.array_equal(solver.log_field(goal), steady_state(free, goal, 0.02))
    with pytest.raises(ValueError):
        solver.log_field((10, 19))  # inside the wall


def test_plugin_keeps_the_factorisation_while_the_window_holds():
    p = np.zeros((60, 80), np.float32)
    p[10:50, 38:41] = 1.0
    grid = OccupancyGrid((0.0, 0.0), 0.1, p)
    pl = Diffusion(DiffusionParams(mode="steady"), StageContext(rng=np.random.default_rng(0)))
    fused = FusedGrid(0.0, grid, None)
    pl.plan(fused, None, (1.0, 3.0), (7.0, 3.0))
    first = pl._steady
    pl.plan(fused, None, (1.0, 3.0), (7.0, 3.0))
    assert first is not None and pl._steady is first


@pytest.mark.parametrize("neighbours", [8, 4])
@pytest.mark.parametrize("shape", [(1, 7), (5, 1), (2, 2), (23, 37), (64, 41)])
def test_dense_fronts_equal_superlu_on_random_masks(neighbours, shape):
    rng = np.random.default_rng(shape[0] * 100 + shape[1] + neighbours)
    for _ in range(3):
        free = rng.random(shape) > 0.25
        cells = np.argwhere(free)
        if len(cells) < 2:
            continue
        goal, start = (tuple(int(v) for v in cells[k]) for k in rng.choice(len(cells), 2))
        a = steady_state(free, goal, 0.02, neighbours, method="fronts")
        b = steady_state(free, goal, 0.02, neighbours, method="superlu")
        ok = np.isfinite(b)
        assert np.array_equal(ok, np.isfinite(a))
        assert np.max(np.abs(a[ok] - b[ok])) < 1e-10
        assert _same_path(ascend(a, start, goal, free), ascend(b, start, goal, free))


def _same_path(p, q):
    return (p is None and q is None) or (p is not None and q is not None and np.array_equal(p, q))


def test_steady_state_rejects_unknown_methods():
    with pytest.raises(ValueError):
        steady_state(_free(), (15, 3), 0.01, method="cg")


def test_steady_solver_parameter():
    with pytest.raises(ValueError):
        DiffusionParams(steady_solver="cg")
    p = np.zeros((40, 50), np.float32)
    p[5:35, 24:27] = 1.0
    grid = OccupancyGrid((0.0, 0.0), 0.1, p)
    paths = []
    for solver in ("fronts", "superlu"):
        params = DiffusionParams(mode="steady", steady_solver=solver)
        pl = Diffusion(params, StageContext(rng=np.random.default_rng(0)))
        paths.append(pl.plan(FusedGrid(0.0, grid, None), None, (0.8, 2.0), (4.2, 2.0)).waypoints)
    assert np.allclose(paths[0], paths[1])

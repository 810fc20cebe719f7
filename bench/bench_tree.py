"""Benchmark of tree YAML: load+validate a 60-node tree, and one tick vs plain py_trees.

Prints figures (not a timed test). Targets (issue 3): loading and validating the 60-node tree
in at most 50 ms; one tick of the built tree at most 1.5x one tick of the same shape built
directly in py_trees with no-op leaves (``py_trees.behaviours.Success/Failure``).

Run: ``.venv/bin/python bench/bench_tree.py``
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path

import py_trees
import yaml

from ace_bt.plugins import Registry, make_plugin_manager
from ace_bt.tree import build_tree, load_tree

GROUPS = 6
LEAVES = ("check", "succeed", "succeed", "succeed", "succeed", "fail")
TAIL = ("fail", "fail", "fail", "fail", "succeed")


def tree_yaml() -> dict:
    """Root selector; six sequences (an inverter and six leaves each, the last failing so
    the selector moves on); five more leaves under the root: 60 nodes, all ticked."""
    groups = []
    for g in range(GROUPS):
        kids = [{"type": "inverter", "child": {"type": "fail", "name": f"F{g}"}}]
        for i, leaf in enumerate(LEAVES):
            name = f"G{g}L{i}"
            if leaf == "check":
                kids.append(
                    {
                        "type": "check_blackboard",
                        "name": name,
                        "params": {"key": "/time", "op": ">=", "value": 0.0},
                    }
                )
            else:
                kids.append({"type": leaf, "name": name})
        groups.append({"type": "sequence", "name": f"G{g}", "memory": False, "children": kids})
    tail = [{"type": leaf, "name": f"T{i}"} for i, leaf in enumerate(TAIL)]
    root = {"type": "selector", "name": "Root", "memory": False, "children": groups + tail}
    return {"tree": "bench", "root": root}


def plain_tree() -> py_trees.trees.BehaviourTree:
    """The same shape in plain py_trees with no-op leaves."""
    B = py_trees.behaviours
    groups = []
    for g in range(GROUPS):
        kids: list = [py_trees.decorators.Inverter(f"I{g}", B.Failure(f"F{g}"))]
        for i, leaf in enumerate(LEAVES):
            cls = B.Failure if leaf == "fail" else B.Success
            kids.append(cls(f"G{g}L{i}"))
        groups.append(py_trees.composites.Sequence(f"G{g}", memory=False, children=kids))
    tail = [(B.Failure if leaf == "fail" else B.Success)(f"T{i}") for i, leaf in enumerate(TAIL)]
    root = py_trees.composites.Selector("Root", memory=False, children=groups + tail)
    return py_trees.trees.BehaviourTree(root)


def per_call(fn, repeat: int) -> float:
    """Median seconds per call over ``repeat`` calls (after one warm-up)."""
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def tick_times(trees: list[py_trees.trees.BehaviourTree], rounds: int = 25, ticks: int = 200):
    """Best seconds per tick of each tree, rounds interleaved (the machine may be loaded)."""
    for tree in trees:
        tree.setup()
        for _ in range(50):
            tree.tick()
    best = [float("inf")] * len(trees)
    for _ in range(rounds):
        for i, tree in enumerate(trees):
            t0 = time.perf_counter()
            for _ in range(ticks):
                tree.tick()
            best[i] = min(best[i], (time.perf_counter() - t0) / ticks)
    return best


def main() -> None:
    behaviours = Registry.collect(make_plugin_manager()).behaviours
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.yaml"
        path.write_text(yaml.safe_dump(tree_yaml(), sort_keys=False))
        spec = load_tree(path, behaviours)
        n = len(spec)
        load = per_call(lambda: load_tree(path, behaviours), 30)
    build = per_call(lambda: build_tree(spec), 30)
    py_trees.blackboard.Blackboard.set("/time", 1.0)
    ours = build_tree(spec)
    ours.setup()
    ours.tick()
    assert ours.root.status == py_trees.common.Status.SUCCESS
    visited = sum(
        1 for node in ours.root.iterate() if node.status != py_trees.common.Status.INVALID
    )
    t_ours, t_plain = tick_times([ours, plain_tree()])
    print(f"tree: {n} nodes, {visited} ticked per tick")
    print(f"load + validate: {load * 1e3:7.2f} ms   (target <= 50 ms)")
    print(f"build (py_trees objects, ports): {build * 1e3:7.2f} ms")
    print(f"one tick, ace-bt tree:         {t_ours * 1e6:7.1f} us")
    print(f"one tick, plain py_trees tree: {t_plain * 1e6:7.1f} us")
    print(f"ratio: {t_ours / t_plain:5.2f}x   (target <= 1.5x; best of interleaved rounds)")


if __name__ == "__main__":
    main()

"""bench/results.py, the docs/results/ page machinery (issue 16, item 2): the experiments a
page runs, and the page written from a small results.csv — the command that regenerates it,
the table, the plot beside it, the commit and the wall time, the generated findings."""

from __future__ import annotations

import csv
import importlib.util
import sys
from pathlib import Path

import pytest
import yaml

from ace_bt.experiment import load_experiment
from ace_bt.sweep import COLUMNS

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def results():
    """bench/results.py as a module (bench/ is not a package; bench_unseen sits beside it)."""
    sys.path.insert(0, str(ROOT / "bench"))
    try:
        spec = importlib.util.spec_from_file_location("bench_results", ROOT / "bench/results.py")
        module = importlib.util.module_from_spec(spec)
        sys.modules["bench_results"] = module  # dataclasses look their module up there
        spec.loader.exec_module(module)
        yield module
    finally:
        sys.modules.pop("bench_results", None)
        sys.path.remove(str(ROOT / "bench"))


def test_each_page_runs_its_variants_on_the_sets_worlds(results, tmp_path):
    planners = results.page_experiment(results.PAGES["planners"], "unseen", cities=10)
    assert [v["name"] for v in planners["variants"]] == [
        "visibility-voronoi",
        "diffusion",
        "grid-astar",
    ]
    assert [w["generate"]["seed"] for w in planners["world"]] == list(range(100000, 100010))
    assert planners["course"] is True and planners["time_limit_s"] == 900
    shipped = results.page_experiment(results.PAGES["slam"], "shipped", shipped_seeds=2)
    assert [Path(w).name for w in shipped["world"]] == ["munich_mini.yaml", "narrow.yaml"]
    assert shipped["seeds"] == [1, 2]
    slam_names = [v["name"] for v in shipped["variants"]]
    assert slam_names == ["rbpf-grid", "rbpf-grid-coarse", "odometry-only", "ground-truth"]
    quick = results.page_experiment(results.PAGES["traversability"], "unseen", quick=True)
    assert len(quick["world"]) == 1 and quick["seeds"] == [1]
    assert quick["time_limit_s"] == results.QUICK_TIME_LIMIT_S
    # every page's experiment is one ace-bt loads, with the traversability page's shaking
    for page in results.PAGES.values():
        for set_name in results.SETS:
            path = tmp_path / f"{page.name}-{set_name}.yaml"
            doc = results.page_experiment(page, set_name, quick=True)
            path.write_text(yaml.safe_dump(doc, sort_keys=False))
            exp = load_experiment(path)
            assert exp.variant_names() == [v["name"] for v in doc["variants"]]
    exp = load_experiment(tmp_path / "traversability-shipped.yaml")
    assert [exp.shaking_for(v) for v in exp.variant_names()] == [False, True, False, True]


def _row(variant, world, seed, success, **metrics):
    row = dict.fromkeys(COLUMNS, "")
    row.update(variant=variant, world=world, seed=seed, success=str(success))
    row.update(reason="goal_reached" if success else "stuck", sim_time_s=300, wall_time_s=120)
    row.update({k: str(v) for k, v in metrics.items()})
    return row


def _write_csv(path: Path, rows) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(rows)


def test_the_page_has_command_commit_wall_time_table_plots_and_findings(results, tmp_path):
    page = results.PAGES["traversability"]
    out, docs = tmp_path / "sweeps", tmp_path / "docs"
    shipped = [
        _row("ace-neighbours", "munich-mini", s, True, **{"trav_accuracy.curb": 0.99})
        for s in range(1, 6)
    ] + [
        _row("height-threshold", "munich-mini", s, False, **{"trav_accuracy.curb": 0.4})
        for s in range(1, 6)
    ]
    unseen = [
        _row(v, f"gen3x3s10000{i}", 1, ok, collisions=i)
        for i in range(2)
        for v, ok in (("ace-neighbours", True), ("height-threshold", i == 0))
    ]
    sets = {}
    for name, rows in (("shipped", shipped), ("unseen", unseen)):
        sr = results.SetRun(name, out / page.name / name)
        _write_csv(sr.csv, rows)
        sr.record(commit="abc1234", started="2026-12-21 20:00 UTC", wall_s=5400, workers=2)
        (sr.folder / "experiment.yaml").write_text(
            f"experiment: x\nworld: [{ROOT}/worlds/a.yaml]\n"
        )
        sets[name] = results.SetRun(name, sr.folder).load()
    command = results.page_command("traversability", cities=10)
    md = results.write_page(page, sets, docs, command)
    text = md.read_text()
    assert md == docs / "traversability.md"
    assert f"```bash\n{command}\n```" in text
    assert command == ".venv/bin/python bench/results.py --pages traversability --cities 10"
    assert "`abc1234`, 2026-12-21 20:00 UTC – 2026-12-21 21:30 UTC (" in text  # start to end
    assert "**Wall time**: 3.0 h in 2 sweeps" in text  # 2 × 5400 s
    assert "episodes' own wall time sums to 28.0 min" in text  # 14 rows × 120 s
    for name in ("shipped", "unseen"):
        png = docs / f"traversability-{name}.png"
        assert png.stat().st_size > 1000
        assert f"]({png.name})" in text
    assert "| metric | ace-neighbours | height-threshold |" in text
    assert "| success [95% Wilson] | 5/5 = 1.00 [0.57, 1.00] | 0/5 = 0.00 [0.00, 0.43] |" in text
    assert "| trav_accuracy.curb | 0.99 ± 0 | 0.4 ± 0 |" in text
    assert "Quick run" not in text
    shows = text.split("## What it shows", 1)[1].split("## What it does not show", 1)[0]
    assert "their 95% intervals do not overlap" in shows  # 5/5 against 0/5
    assert "intervals overlap, so these runs do not tell them apart" in shows  # 2/2 vs 1/2
    assert "best ace-neighbours 0.99 ± 0, worst height-threshold 0.4 ± 0" in shows
    assert "ace-neighbours 5/5 vs 2/2; height-threshold 0/5 vs 1/2" in shows
    assert page.not_shown in text
    assert "```yaml\nexperiment: x\nworld: [worlds/a.yaml]\n```" in text  # no local paths
    assert str(ROOT) not in text
    index = results.write_index(docs).read_text()
    assert "](traversability.md)" in index and "`abc1234`" in index


def test_a_quick_page_says_so(results, tmp_path):
    page = results.PAGES["planners"]
    sr = results.SetRun("shipped", tmp_path / "s")
    _write_csv(sr.csv, [_row("diffusion", "narrow", 1, True)])
    sr.record(commit="def5678+dirty", started="2026-12-21 21:00 UTC", wall_s=30, workers=1)
    command = results.page_command("planners", cities=1, quick=True)
    assert command == ".venv/bin/python bench/results.py --pages planners --quick"
    text = results.write_page(page, {"shipped": sr}, tmp_path / "d", command, quick=True)
    text = text.read_text()
    assert "**Quick run**" in text and "`def5678+dirty`" in text
    assert "diffusion succeeds in 1/1" in text
    assert "**Wall time**: 0.5 min in 1 sweep with 1 worker(s)" in text
    assert "*(quick run, not the figures)*" in results.write_index(tmp_path / "d").read_text()


def test_the_defaults_run_once_for_every_page_at_one_commit(results, tmp_path):
    """SPEC's defaults are a variant of all three pages: rows one page ran are shared with
    the others, renamed, but only from sweeps at the same clean commit."""
    pages = results.PAGES
    exps = {n: results.page_experiment(pages[n], "unseen", quick=True) for n in pages}
    config = {
        (n, v["name"]): results.variant_config(exps[n], v)
        for n in pages
        for v in exps[n]["variants"]
    }
    defaults = {
        config["planners", "visibility-voronoi"],
        config["slam", "rbpf-grid"],
        config["traversability", "ace-neighbours"],
    }
    assert len(defaults) == 1
    assert config["traversability", "ace-neighbours-shaking"] not in defaults
    assert config["planners", "diffusion"] not in defaults
    assert config["slam", "rbpf-grid-coarse"] not in defaults

    sr = results.SetRun("unseen", tmp_path / "planners" / "unseen")
    city = exps["planners"]["world"][0]["generate"]["seed"]
    world = f"gen3x3s{city}"
    _write_csv(
        sr.csv,
        [
            _row("visibility-voronoi", world, 1, True, slam_ate_m=0.2),
            _row("diffusion", world, 1, False),
        ],
    )
    (sr.folder / "experiment.yaml").write_text(yaml.safe_dump(exps["planners"]))
    sr.record(commit="abc1234", started="s", wall_s=1, workers=1)
    exp = exps["slam"]
    assert results.share_rows(pages["slam"], "unseen", tmp_path, exp, "abd0000") == 0
    assert results.share_rows(pages["slam"], "unseen", tmp_path, exp, "abc1234+dirty") == 0
    assert results.share_rows(pages["slam"], "unseen", tmp_path, exp, "abc1234") == 1
    with open(tmp_path / "slam" / "unseen" / "results.csv", newline="") as fh:
        (row,) = list(csv.DictReader(fh))
    assert (row["variant"], row["world"], row["slam_ate_m"]) == ("rbpf-grid", world, "0.2")
    # already there: not copied twice
    assert results.share_rows(pages["slam"], "unseen", tmp_path, exp, "abc1234") == 0


def test_write_only_prints_the_command_the_rows_were_made_with(results, tmp_path, capsys):
    """``--write-only`` without the run's flags still gives the page the run's command (a
    call without ``--shipped-seeds 3`` once printed one that would run all six seeds)."""
    out, docs = tmp_path / "sweeps", tmp_path / "docs"
    made = dict(cities=10, quick=False, shipped_seeds=3, time_limit_s=None)
    for name in ("shipped", "unseen"):
        sr = results.SetRun(name, out / "planners" / name)
        _write_csv(sr.csv, [_row("diffusion", "narrow", 1, True)])
        sr.record(commit="abc1234", started="2026-12-21 20:00 UTC", wall_s=60, workers=2)
        sr.record(
            commit="abc1234", started="2026-12-21 21:00 UTC", wall_s=60, workers=2, options=made
        )
    argv = ["--pages", "planners", "--write-only", "--out", str(out), "--docs", str(docs)]
    assert results.main(argv) == 0
    text = (docs / "planners.md").read_text()
    assert "bench/results.py --pages planners --cities 10 --shipped-seeds 3\n```" in text
    assert "not this call's" in capsys.readouterr().err
    # logs from before the options were recorded: the call's flags, as before
    for name in ("shipped", "unseen"):
        log = out / "planners" / name / "runs.json"
        log.write_text(log.read_text().replace('"options"', '"other"'))
    assert results.main([*argv, "--cities", "5"]) == 0
    assert "--pages planners --cities 5\n```" in (docs / "planners.md").read_text()

"""The report of a sweep: per-group statistics of a results.csv, as text, Markdown and a plot.

What it is: :func:`write_report` (``ace-bt report CSV``, and the end of every ``ace-bt
sweep``): episodes grouped by variant (and by world too when the CSV holds several), each
group's success rate with its 95% Wilson score interval and, for every column that holds
numbers (every numeric summary.json field: clearance, interactions, goal distance, ...),
mean ± sample standard deviation over the episodes that report it. It writes
``results.md`` (the tables) and ``comparison.png`` (one panel per metric, error bars) beside
the CSV and returns the text and the paths. What it is not: the sweep (:mod:`ace_bt.sweep`)
or a statistics package: no tests of significance; the interval is a binomial one on the
success rate only, and a metric's ± is its spread, not an interval on its mean. Two sweeps of
the same episodes are compared pair by pair in :mod:`ace_bt.paired`.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

from ace_bt.errors import InputError

NOT_METRICS = frozenset({"variant", "world", "seed", "success", "reason", "out_dir", "oracles"})
"""results.csv columns that are keys or text, never averaged."""

UNITS = {
    "sim_time_s": "s",
    "wall_time_s": "s",
    "path_length_m": "m",
    "min_clearance_m": "m",
    "min_person_distance_m": "m",
    "slam_ate_m": "m",
    "goal_distance_m": "m",
    "carriageway_unled_s": "s",
    "map_agreement": "fraction",
    "map_iou": "fraction",
    "trav_accuracy": "fraction",
}
"""Units for the axis labels; a ``stage_ms.*`` column is ms per simulated second."""


def unit_of(column: str) -> str:
    """A column's unit ("" for counts): its own, its keyed field's (``trav_accuracy.curb``)."""
    if column.startswith("stage_ms"):
        return "ms/sim s"
    return UNITS.get(column, UNITS.get(column.split(".", 1)[0], ""))


Z_95 = 1.959963984540054


def wilson_interval(successes: int, n: int, z: float = Z_95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion (95% for the default ``z``).

    Unlike the normal approximation it stays inside [0, 1] and is not empty at 0 or n
    successes, which small sweeps hit all the time. (0, 1) for n = 0.
    """
    if n <= 0:
        return (0.0, 1.0)
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    # at 0 or n successes the bound is exactly 0 or 1 (rounding would leave 1e-17 off it)
    lo = 0.0 if successes <= 0 else max(0.0, centre - half)
    hi = 1.0 if successes >= n else min(1.0, centre + half)
    return (lo, hi)


@dataclass(frozen=True)
class Spread:
    """Mean and sample standard deviation of one metric over ``n`` episodes."""

    mean: float
    std: float
    n: int

    def text(self) -> str:
        return f"{self.mean:.3g} ± {self.std:.2g}" if self.n > 1 else f"{self.mean:.3g}"


@dataclass
class Group:
    """The episodes of one variant (and world)."""

    label: str
    n: int = 0
    successes: int = 0
    metrics: dict[str, Spread] = field(default_factory=dict)

    @property
    def success_rate(self) -> float:
        return self.successes / self.n if self.n else 0.0

    @property
    def success_interval(self) -> tuple[float, float]:
        return wilson_interval(self.successes, self.n)

    def success_text(self) -> str:
        lo, hi = self.success_interval
        return f"{self.successes}/{self.n} = {self.success_rate:.2f} [{lo:.2f}, {hi:.2f}]"


@dataclass(frozen=True)
class Report:
    """What :func:`write_report` made."""

    text: str
    markdown: Path
    plot: Path
    groups: list[Group]


def row_succeeded(row: dict[str, str]) -> bool:
    """Whether a results.csv row's episode succeeded (judged on the truth by the runner)."""
    return row.get("success") == "True"


def cell_number(value: str | None) -> float | None:
    """A results.csv cell as a finite number, or None (empty, text, nan, inf)."""
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def read_results(csv_path: str | Path) -> list[dict[str, str]]:
    """The rows of a sweep's results.csv (InputError when it is not one)."""
    path = Path(csv_path)
    if not path.is_file():
        raise InputError("no such file", str(path))
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    if not rows or "variant" not in rows[0]:
        raise InputError(
            "not a results.csv of ace-bt sweep (no rows or no 'variant' column)", str(path)
        )
    return rows


def metric_columns(rows: list[dict[str, str]]) -> list[str]:
    """The columns, in CSV order, that hold a number in at least one row."""
    return [
        c
        for c in rows[0]
        if c not in NOT_METRICS and any(cell_number(r.get(c)) is not None for r in rows)
    ]


def spread(values: list[float]) -> Spread:
    """Mean and sample standard deviation (0 for one value)."""
    n = len(values)
    mean = sum(values) / n
    var = sum((v - mean) ** 2 for v in values) / (n - 1) if n > 1 else 0.0
    if min(values) == max(values):  # equal values: no spread (not a rounding residue)
        mean, var = values[0], 0.0
    return Spread(mean, math.sqrt(var), n)


def group_rows(rows: list[dict[str, str]], by_world: bool | None = None) -> list[Group]:
    """Groups by variant, or by variant and world (default: when the rows span several
    worlds)."""
    if by_world is None:
        by_world = len({r.get("world") for r in rows}) > 1
    columns = metric_columns(rows)
    members: dict[str, list[dict[str, str]]] = {}
    for r in rows:
        label = f"{r['variant']} / {r.get('world')}" if by_world else r["variant"]
        members.setdefault(label, []).append(r)
    groups = []
    for label, rs in members.items():
        g = Group(label, n=len(rs), successes=sum(map(row_succeeded, rs)))
        for c in columns:
            values = [x for x in (cell_number(r.get(c)) for r in rs) if x is not None]
            if values:
                g.metrics[c] = spread(values)
        groups.append(g)
    return groups


def _table(groups: list[Group], columns: list[str], markdown: bool) -> list[str]:
    """Metrics as rows, groups as columns (a handful of variants fits a terminal)."""
    head = ["metric", *(g.label for g in groups)]
    body = [["success [95% Wilson]", *(g.success_text() for g in groups)]]
    for c in columns:
        unit = unit_of(c)
        name = f"{c} ({unit})" if unit and unit != "fraction" else c
        body.append([name, *(g.metrics[c].text() if c in g.metrics else "-" for g in groups)])
    if markdown:
        lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        return lines + ["| " + " | ".join(row) + " |" for row in body]
    widths = [max(len(row[i]) for row in [head, *body]) for i in range(len(head))]
    fmt = "  ".join(f"{{:<{w}}}" if i == 0 else f"{{:>{w}}}" for i, w in enumerate(widths))
    lines = [fmt.format(*head), "-" * (sum(widths) + 2 * (len(widths) - 1))]
    return lines + [fmt.format(*row) for row in body]


def markdown_table(groups: list[Group], columns: list[str]) -> str:
    """The report's table in Markdown: success [Wilson 95%], then ``columns``, groups across."""
    return "\n".join(_table(groups, columns, markdown=True))


def write_report(csv_path: str | Path, title: str | None = None) -> Report:
    """The tables (returned as text, and written to ``results.md``) and ``comparison.png``
    beside the CSV."""
    path = Path(csv_path)
    rows = read_results(path)
    groups = group_rows(rows)
    columns = metric_columns(rows)
    title = title or f"{path.parent.name}: {len(rows)} episodes"
    text = "\n".join([title, "", *_table(groups, columns, markdown=False)])
    md = path.parent / "results.md"
    md.write_text(
        "\n".join(
            [
                f"# {title}",
                "",
                f"From `{path.name}`: success with its 95% Wilson score interval; every other",
                "cell is mean ± sample standard deviation over the episodes that report it.",
                "",
                *_table(groups, columns, markdown=True),
                "",
            ]
        ),
        encoding="utf-8",
    )
    png = path.parent / "comparison.png"
    plot_groups(groups, columns, png, title)
    return Report(text, md, png, groups)


def plot_groups(groups: list[Group], columns: list[str], png: Path, title: str) -> None:
    """comparison.png's plot: a success panel (Wilson whiskers), then one per column."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    panels = ["success", *columns]
    ncols = min(4, len(panels))
    nrows = math.ceil(len(panels) / ncols)
    fig, axes = plt.subplots(
        nrows, ncols, figsize=(3.4 * ncols, 2.9 * nrows), dpi=100, squeeze=False
    )
    x = list(range(len(groups)))
    names = [g.label for g in groups]
    try:
        for ax, col in zip(axes.ravel(), panels, strict=False):
            if col == "success":
                values = [g.success_rate for g in groups]
                # clipped: at 0/n or n/n the bound equals the rate up to rounding
                lo = [max(0.0, g.success_rate - g.success_interval[0]) for g in groups]
                hi = [max(0.0, g.success_interval[1] - g.success_rate) for g in groups]
                ax.bar(x, values, yerr=[lo, hi], capsize=3, color="tab:green")
                ax.set_ylim(0, 1.05)
                ax.set_title("success rate (95% Wilson)", fontsize=9)
            else:
                spreads = [g.metrics.get(col) for g in groups]
                values = [s.mean if s else 0.0 for s in spreads]
                errs = [s.std if s else 0.0 for s in spreads]
                ax.bar(x, values, yerr=errs, capsize=3, color="tab:blue")
                unit = unit_of(col)
                ax.set_title(col, fontsize=9)
                if unit:
                    ax.set_ylabel(unit, fontsize=8)
            ax.set_xticks(x, names, rotation=30, ha="right", fontsize=7)
            ax.tick_params(axis="y", labelsize=7)
        for ax in axes.ravel()[len(panels) :]:
            ax.set_visible(False)
        fig.suptitle(f"{title} (bars: mean, whiskers: ± 1 std; success: Wilson 95%)", fontsize=10)
        fig.tight_layout()
        fig.savefig(png)
    finally:
        plt.close(fig)

"""Two sweeps of the same episodes side by side: which ones a change won, which it lost.

What it is: :func:`compare_sweeps` (``ace-bt report CSV --against BASE``). It pairs the rows
of two results.csv files by (variant, world, seed), so that each pair is one episode run
before and after a change. For each variant it counts the pairs both runs succeeded in, the
ones only the change or only the base succeeded in, and the ones neither did. It gives the
exact two-sided McNemar test on those discordant pairs (a binomial test: under "no
difference" a discordant pair is as likely to go either way). It also compares contacts and
the median of the paired differences of a few metrics, and lists the episodes that flipped.

Why: outcomes are chaotic, and a rounding change reshuffles every trajectory. "12/20 against
11/20" says little. Four episodes won and three lost (p = 1) say that the change moved
outcomes about more than it improved them. Whether the same cities keep failing says where
to look next.

Variants pair by name. A base with a single variant pairs with every variant of the other
file, so that a one-variant sweep of the old code can be the base of a sweep with several.
What it is not: the per-sweep table (:mod:`ace_bt.report`) or a statistics package: one exact
test, no corrections for looking at several variants.
"""

from __future__ import annotations

import math
import statistics
from dataclasses import dataclass, field

from ace_bt.errors import InputError
from ace_bt.report import cell_number, read_results, row_succeeded

PAIRED_METRICS = ("slam_ate_m", "goal_distance_m", "sim_time_s", "min_clearance_m")
"""Columns whose paired differences (change − base) are summarised, when both rows hold them."""

Key = tuple[str, str]
"""(world, seed): one episode within a variant."""


def mcnemar_exact(only_change: int, only_base: int) -> float:
    """The exact two-sided McNemar p-value for ``only_change`` against ``only_base``
    discordant pairs: twice the smaller binomial(n, 1/2) tail, at most 1 (1 when n = 0)."""
    if only_change < 0 or only_base < 0:
        raise ValueError("counts must not be negative")
    n = only_change + only_base
    if n == 0:
        return 1.0
    k = min(only_change, only_base)
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2.0**n
    return min(1.0, 2.0 * tail)


@dataclass
class VariantComparison:
    """One variant's paired episodes, change against base."""

    variant: str
    base_variant: str
    both: list[Key] = field(default_factory=list)
    only_change: list[Key] = field(default_factory=list)
    only_base: list[Key] = field(default_factory=list)
    neither: list[Key] = field(default_factory=list)
    contacts: tuple[int, int] = (0, 0)
    """Collisions summed over the pairs: (change, base)."""
    contact_runs: tuple[int, int] = (0, 0)
    """Pairs whose run had at least one collision: (change, base)."""
    median_difference: dict[str, float] = field(default_factory=dict)
    """Per metric of :data:`PAIRED_METRICS`: median over the pairs of change − base."""
    unpaired: int = 0
    """Episodes that only one of the two files holds (of this variant and its partner)."""

    @property
    def pairs(self) -> int:
        return len(self.both) + len(self.only_change) + len(self.only_base) + len(self.neither)

    def outcome_list(self, change_succeeded: bool, base_succeeded: bool) -> list[Key]:
        """The list an episode with these two outcomes belongs to."""
        if change_succeeded:
            return self.both if base_succeeded else self.only_change
        return self.only_base if base_succeeded else self.neither

    @property
    def p_value(self) -> float:
        return mcnemar_exact(len(self.only_change), len(self.only_base))

    def lines(self) -> list[str]:
        """The comparison as text lines."""
        n = self.pairs
        won, lost = len(self.only_change), len(self.only_base)
        after = len(self.both) + won
        before = len(self.both) + lost
        name = self.variant
        if self.variant != self.base_variant:
            name = f"{self.variant} against {self.base_variant}"
        out = [
            f"{name}: {n} paired episodes",
            f"  success         {after}/{n} against {before}/{n}: both {len(self.both)}, "
            f"only this {won}, only the base {lost}, neither {len(self.neither)} "
            f"(exact McNemar p = {self.p_value:.3g})",
            f"  contacts        {self.contacts[0]} in {self.contact_runs[0]} runs against "
            f"{self.contacts[1]} in {self.contact_runs[1]}",
        ]
        for metric, diff in self.median_difference.items():
            out.append(f"  {metric:<15} median of the paired differences {diff:+.3g}")
        if won:
            out.append("  won:  " + " ".join(_key_text(k) for k in self.only_change))
        if lost:
            out.append("  lost: " + " ".join(_key_text(k) for k in self.only_base))
        if self.unpaired:
            out.append(f"  ({self.unpaired} episodes only one of the two files holds)")
        return out


def _key_text(key: Key) -> str:
    world, seed = key
    return f"{world}/s{seed}"


def _by_variant(rows: list[dict[str, str]]) -> dict[str, dict[Key, dict[str, str]]]:
    out: dict[str, dict[Key, dict[str, str]]] = {}
    for r in rows:
        out.setdefault(r["variant"], {})[(r.get("world", ""), r.get("seed", ""))] = r
    return out


def _collisions(row: dict[str, str]) -> int:
    x = cell_number(row.get("collisions"))
    return int(x) if x is not None else 0


def compare_variant(
    variant: str,
    change: dict[Key, dict[str, str]],
    base_variant: str,
    base: dict[Key, dict[str, str]],
) -> VariantComparison:
    """Pair one variant's rows with the base's by (world, seed) and count."""
    cmp = VariantComparison(variant, base_variant)
    keys = sorted(set(change) & set(base))
    cmp.unpaired = len(set(change) ^ set(base))
    diffs: dict[str, list[float]] = {m: [] for m in PAIRED_METRICS}
    contacts = [0, 0]
    runs = [0, 0]
    for key in keys:
        a, b = change[key], base[key]
        cmp.outcome_list(row_succeeded(a), row_succeeded(b)).append(key)
        for i, row in enumerate((a, b)):
            c = _collisions(row)
            contacts[i] += c
            runs[i] += c > 0
        for m in PAIRED_METRICS:
            xa, xb = cell_number(a.get(m)), cell_number(b.get(m))
            if xa is not None and xb is not None:
                diffs[m].append(xa - xb)
    cmp.contacts = (contacts[0], contacts[1])
    cmp.contact_runs = (runs[0], runs[1])
    cmp.median_difference = {m: statistics.median(v) for m, v in diffs.items() if v}
    return cmp


def compare_files(change_csv: str, base_csv: str) -> list[VariantComparison]:
    """:func:`compare_sweeps` of two results.csv files (InputError naming the file when one
    is not a results.csv, or when the base has no partner for a variant)."""
    return compare_sweeps(read_results(change_csv), read_results(base_csv), base_csv)


def compare_sweeps(
    change_rows: list[dict[str, str]], base_rows: list[dict[str, str]], base_file: str = ""
) -> list[VariantComparison]:
    """Every variant of ``change_rows`` against its partner in ``base_rows`` (module
    docstring); InputError when a variant has no partner or no episode pairs."""
    change, base = _by_variant(change_rows), _by_variant(base_rows)
    out = []
    for variant, rows in change.items():
        if variant in base:
            partner = variant
        elif len(base) == 1:
            partner = next(iter(base))
        else:
            raise InputError(
                f"variant {variant!r} is not in the base sweep, whose variants are "
                f"{sorted(base)} (a base with one variant pairs with any)",
                base_file or None,
            )
        cmp = compare_variant(variant, rows, partner, base[partner])
        if cmp.pairs == 0:
            raise InputError(
                f"variant {variant!r} and the base's {partner!r} share no (world, seed)",
                base_file or None,
            )
        out.append(cmp)
    return out

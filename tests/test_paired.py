"""Two sweeps paired episode by episode (ace_bt.paired, ``ace-bt report CSV --against BASE``)."""

from __future__ import annotations

import csv
import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from ace_bt import cli
from ace_bt.errors import InputError
from ace_bt.paired import compare_files, compare_sweeps, mcnemar_exact

COLUMNS = ["variant", "world", "seed", "success", "reason", "collisions", "slam_ate_m"]


def row(variant, world, seed, success, collisions=0, ate=0.1):
    return {
        "variant": variant,
        "world": world,
        "seed": str(seed),
        "success": str(success),
        "reason": "goal_reached" if success else "stuck",
        "collisions": str(collisions),
        "slam_ate_m": str(ate),
    }


def write_csv(path, rows):
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(rows)
    return str(path)


def test_mcnemar_exact_known_values():
    assert mcnemar_exact(0, 0) == 1.0
    assert mcnemar_exact(5, 0) == pytest.approx(2 / 32)  # five flips, all one way
    assert mcnemar_exact(0, 5) == pytest.approx(2 / 32)
    assert mcnemar_exact(6, 6) == 1.0
    assert mcnemar_exact(9, 1) == pytest.approx(2 * 11 / 1024)


@given(st.integers(0, 60), st.integers(0, 60))
def test_mcnemar_exact_is_a_symmetric_probability(a, b):
    p = mcnemar_exact(a, b)
    assert 0.0 < p <= 1.0
    assert p == mcnemar_exact(b, a)


@given(st.integers(1, 60), st.data())
def test_mcnemar_exact_falls_as_the_flips_go_one_way(n, data):
    """With the number of discordant pairs fixed, a more lopsided split is less likely
    under "no difference"."""
    k = data.draw(st.integers(0, n // 2))
    more_lopsided = max(0, k - 1)
    assert mcnemar_exact(n - more_lopsided, more_lopsided) <= mcnemar_exact(n - k, k)


def test_episodes_pair_by_world_and_seed_and_flips_are_named():
    base = [row("defaults", "w", s, ok, collisions=c)
            for s, ok, c in [(1, True, 0), (2, True, 2), (3, False, 1), (4, False, 0)]]  # fmt: skip
    change = [row("defaults", "w", s, ok)
              for s, ok in [(4, True), (3, True), (2, False), (1, True), (9, True)]]  # fmt: skip
    (cmp,) = compare_sweeps(change, base)
    assert cmp.pairs == 4
    assert cmp.both == [("w", "1")]
    assert cmp.only_change == [("w", "3"), ("w", "4")]
    assert cmp.only_base == [("w", "2")]
    assert cmp.neither == []
    assert cmp.unpaired == 1  # seed 9 has no partner
    assert cmp.contacts == (0, 3) and cmp.contact_runs == (0, 2)
    assert cmp.p_value == pytest.approx(1.0)
    text = "\n".join(cmp.lines())
    assert "3/4 against 2/4" in text
    assert "won:  w/s3 w/s4" in text and "lost: w/s2" in text


def test_a_one_variant_base_pairs_with_every_variant_and_medians_are_change_minus_base():
    base = [row("defaults", "w", s, False, ate=0.3) for s in (1, 2, 3)]
    change = [row("a", "w", s, True, ate=0.1) for s in (1, 2, 3)]
    change += [row("b", "w", s, False, ate=0.5) for s in (1, 2, 3)]
    a, b = compare_sweeps(change, base)
    assert (a.variant, a.base_variant, len(a.only_change)) == ("a", "defaults", 3)
    assert (b.variant, b.base_variant, len(b.neither)) == ("b", "defaults", 3)
    assert math.isclose(a.median_difference["slam_ate_m"], -0.2)
    assert math.isclose(b.median_difference["slam_ate_m"], 0.2)
    assert "goal_distance_m" not in a.median_difference  # neither file has the column


def test_a_variant_without_partner_is_an_input_error_naming_the_base(tmp_path):
    base = write_csv(tmp_path / "base.csv", [row("x", "w", 1, True), row("y", "w", 1, True)])
    change = write_csv(tmp_path / "change.csv", [row("z", "w", 1, True)])
    with pytest.raises(InputError, match="'z' is not in the base sweep") as err:
        compare_files(change, base)
    assert err.value.file == base
    other = write_csv(tmp_path / "other.csv", [row("x", "v", 7, True)])
    with pytest.raises(InputError, match="share no"):
        compare_files(other, write_csv(tmp_path / "b2.csv", [row("x", "w", 1, True)]))


def test_ace_bt_report_against_prints_the_paired_comparison(tmp_path, capsys):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    base = write_csv(tmp_path / "b" / "results.csv", [row("d", "w", s, s > 1) for s in (1, 2, 3)])
    change = write_csv(tmp_path / "a" / "results.csv", [row("d", "w", s, s < 3) for s in (1, 2, 3)])
    assert cli.main(["report", change, "--against", base]) == 0
    out = capsys.readouterr().out
    assert "against " + base in out
    assert "2/3 against 2/3: both 1, only this 1, only the base 1, neither 0" in out
    assert "won:  w/s1" in out and "lost: w/s3" in out

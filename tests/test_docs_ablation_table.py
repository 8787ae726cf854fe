"""docs/make_ablation_table.py keeps the pairs with the reference and orients them variant-first."""

import importlib.util
import sys
from pathlib import Path

import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location(
    "make_ablation_table", ROOT / "docs" / "make_ablation_table.py"
)
table = sys.modules["make_ablation_table"] = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(table)


def _pair(a, b, mean_a, mean_b, g, episode=100, measure="final_error"):
    return {
        "env": "w", "measure": measure, "episode": episode, "subspace": "s",
        "learner_a": a, "learner_b": b, "n_a": 5, "n_b": 4, "mean_a": mean_a, "mean_b": mean_b,
        "hedges_g": g, "cliffs_delta": 0.5 if g > 0 else -0.5, "welch_p_holm": 0.01, "welch_p_bh": 0.004,
        "difference": "x", "tested": "t", "noninferiority": "inconclusive", "noninferiority_p_holm": 0.3,
    }  # fmt: skip


def test_variants_against_the_reference_with_effects_signed_for_the_variant(tmp_path):
    rows = [
        _pair("ref", "v1", 0.1, 0.3, -2.0),  # reference on side a: flipped
        _pair("v2", "ref", 0.05, 0.1, -1.0),  # reference on side b: kept
        _pair("v1", "v2", 0.3, 0.05, 3.0),  # no reference: left out
        _pair("ref", "v1", 0.9, 0.9, 0.0, episode=50),  # an earlier evaluation: left out
        _pair("ref", "v1", 0.2, 0.4, -1.0, measure="mean_error"),  # another measure: left out
    ]
    pd.DataFrame(rows).to_csv(tmp_path / "comparisons.csv", index=False)
    got = table.ablation_rows(tmp_path, "ref", "final_error")
    assert [r[0] for r in got] == ["v1", "v2"]
    v1, v2 = got
    assert v1[2:6] == ["5, 4", "0.1", "0.3", "2"] and v1[6] == "0.5"
    assert v2[2:6] == ["4, 5", "0.1", "0.05", "-1"] and v2[6] == "-0.5"


def test_the_exploratory_columns_name_the_lower_group_where_bh_p_is_small(tmp_path):
    rows = [_pair("ref", "v1", 0.1, 0.3, -2.0), _pair("v2", "ref", 0.05, 0.1, -1.0)]
    rows[1]["welch_p_bh"] = 0.2
    pd.DataFrame(rows).to_csv(tmp_path / "comparisons.csv", index=False)
    v1, v2 = table.ablation_rows(tmp_path, "ref", "final_error", exploratory=True)
    assert v1[-2:] == ["0.004", "reference"]  # v1 errs more: the reference is lower
    assert v2[-2:] == ["0.2", "–"]  # not significant: no group named
    assert len(table.ablation_rows(tmp_path, "ref", "final_error")[0]) == len(table.COLUMNS)


def test_an_unknown_reference_names_the_groups(tmp_path):
    pd.DataFrame([_pair("ref", "v1", 0.1, 0.3, -2.0)]).to_csv(tmp_path / "comparisons.csv", index=False)
    with pytest.raises(SystemExit, match="groups: \\['ref', 'v1'\\]"):
        table.ablation_rows(tmp_path, "nope", "final_error")


def test_a_variant_is_named_by_what_it_changes():
    reference = "saht competence=sgim planning_cost=1.0"
    assert table.short_name("saht competence=chime planning_cost=1.0", reference) == "competence=chime"
    assert table.short_name(reference, reference) == "reference"
    assert table.short_name("chime", "saht") == "chime"


def _write_quantities(path, rows):
    """A report's per-group quantity table (hierarchy.csv, planning.csv) with these rows."""
    pd.DataFrame(rows, columns=["env", "group", "quantity", "value", "seeds"]).to_csv(path, index=False)


def test_the_hierarchy_table_has_a_row_per_variant_reference_first(tmp_path):
    rows = [
        ["w", "s p=2", "precision", "1 ± 0", "2/2"],
        ["w", "s p=2", "found a->b", "never", "0/2"],
        ["w", "s p=1", "precision", "0.5 ± 0.1", "2/2"],
        ["w", "s p=1", "found a->b", "episode 35, 40 primitives (median)", "2/2"],
    ]
    _write_quantities(tmp_path / "hierarchy.csv", rows)
    header, got = table.hierarchy_rows(tmp_path, "s p=1")
    assert header == ["variant", "precision", "a->b"]
    assert got == [["reference", "0.5 ± 0.1", "2/2 @ 35"], ["p=2", "1 ± 0", "0/2"]]


def test_the_planning_table_has_a_row_per_variant_reference_first(tmp_path):
    rows = [
        ["w", "s p=2", "nodes per planned goal, first fifth", "70", "5"],
        ["w", "s p=2", "nodes per planned goal fell (first → last fifth)", "3/5", "5"],
        ["w", "s p=1", "nodes per planned goal, first fifth", "130", "5"],
        ["w", "s p=1", "nodes per planned goal fell (first → last fifth)", "5/5", "5"],
    ]
    _write_quantities(tmp_path / "planning.csv", rows)
    header, got = table.planning_rows(tmp_path, "s p=1")
    assert header == [
        "variant",
        "nodes per planned goal, first fifth",
        "nodes per planned goal fell (first → last fifth)",
    ]
    assert got == [["reference", "130", "5/5"], ["p=2", "70", "3/5"]]

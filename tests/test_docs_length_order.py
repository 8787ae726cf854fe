"""docs/make_length_order.py counts the seeds whose chosen policy lengths rise with the task."""

import importlib.util
import sys
from pathlib import Path

import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("make_length_order", ROOT / "docs" / "make_length_order.py")
order = sys.modules["make_length_order"] = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(order)


def _lengths(tmp_path, rows):
    cols = ["group", "seed", "test_set", "mean_length"]
    pd.DataFrame(rows, columns=cols).to_csv(tmp_path / "chosen_lengths.csv", index=False)


def test_a_seed_counts_only_when_every_level_is_below_the_next(tmp_path):
    _lengths(tmp_path, [
        ("g", 0, "a", 1.0), ("g", 0, "b", 2.0), ("g", 0, "c", 2.5), ("g", 0, "d", 4.0),  # in order
        ("g", 1, "a", 1.0), ("g", 1, "b", 2.0), ("g", 1, "c", 4.0), ("g", 1, "d", 3.0),  # c > d
        ("h", 0, "a", 3.0), ("h", 0, "b", 2.0), ("h", 0, "c", 2.5), ("h", 0, "d", 4.0),  # a > b
    ])  # fmt: skip
    table = order.order_table(tmp_path, "a<b,c<d").split("\n")
    assert table[2] == "| g | a<b,c<d | 1 of 2 |"
    assert table[3] == "| h | a<b,c<d | 0 of 1 |"


def test_bad_orders_and_unknown_test_sets_are_refused_by_name(tmp_path):
    _lengths(tmp_path, [("g", 0, "a", 1.0), ("g", 0, "b", 2.0)])
    with pytest.raises(SystemExit, match="at least two levels"):
        order.parse_order("a")
    with pytest.raises(SystemExit, match="no test set \\['z'\\]"):
        order.order_table(tmp_path, "a<z")

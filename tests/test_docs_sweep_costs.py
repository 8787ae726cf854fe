"""docs/sweep_costs.py sums what the finished runs of a sweep recorded."""

import importlib.util
import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("sweep_costs", ROOT / "docs" / "sweep_costs.py")
costs = sys.modules["sweep_costs"] = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(costs)


def _run(sweep, name, learner, seed, cpu, wall):
    run = sweep / "runs" / name
    run.mkdir(parents=True)
    summary = {"learner": learner, "seed": seed, "cpu_seconds": cpu, "wall_seconds": wall}
    (run / "summary.json").write_text(json.dumps(summary))


def test_a_sweep_costs_the_sum_of_its_finished_runs(tmp_path):
    sweep = tmp_path / "yumi"
    _run(sweep, "a", "sgim-pb", 0, 30.0, 40.0)
    _run(sweep, "b", "sgim-pb", 1, 50.0, 60.0)
    _run(sweep, "c", "im-pb", 2, 100.0, 3500.0)
    (sweep / "runs" / "unfinished").mkdir()  # no summary.json: not counted
    row = costs.cost_row(sweep)
    assert row == ["yumi", "im-pb, sgim-pb", "0-2", "3", "3 min", "30-100 s", "1 h 00 min"]


def test_seeds_that_are_not_a_range_are_listed():
    assert costs._seeds([4, 0, 2, 2]) == "0,2,4"
    assert costs._seeds([3]) == "3"


def test_a_directory_without_finished_runs_is_refused_by_name(tmp_path):
    (tmp_path / "empty" / "runs").mkdir(parents=True)
    with pytest.raises(SystemExit, match="empty: no finished run"):
        costs.cost_row(tmp_path / "empty")
    with pytest.raises(SystemExit, match="no runs/ directory"):
        costs.cost_row(tmp_path)

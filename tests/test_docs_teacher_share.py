"""docs/make_teacher_share.py: per seed, the teacher share of each goal subspace (claim 3)."""

import importlib.util
import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("make_teacher_share", ROOT / "docs" / "make_teacher_share.py")
share = sys.modules["make_teacher_share"] = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(share)


def _run(path: Path, seed: int, episodes: list[tuple[str, str]]) -> Path:
    path.mkdir(parents=True)
    (path / "config.json").write_text(json.dumps({"run": {"learner": "sgim-pb", "seed": seed}}))
    lines = ["episode,goal_subspace,strategy,policy_length"]
    lines += [f"{i},{subspace},{strategy},1" for i, (subspace, strategy) in enumerate(episodes)]
    (path / "episodes.csv").write_text("\n".join(lines) + "\n")
    return path


def test_shares_are_per_subspace_and_the_criterion_counts_runs(tmp_path):
    spread = [("a", "autonomous")] * 9 + [("a", "policy-teacher")]  # a: 0.1
    spread += [("b", "procedural-teacher")] * 3 + [("b", "procedural")] * 7  # b: 0.3
    even = [("a", "policy-teacher"), ("a", "autonomous"), ("b", "procedural-teacher"), ("b", "procedural")]
    runs = [_run(tmp_path / "r1", 1, even), _run(tmp_path / "r0", 0, spread)]
    lines = share.share_table(runs, ratio=2.0).split("\n")
    assert lines[0] == "| learner | seed | a | b | largest ÷ smallest |"
    assert lines[2] == "| sgim-pb | 0 | 0.100 | 0.300 | 3.00 |"
    assert lines[3] == "| sgim-pb | 1 | 0.500 | 0.500 | 1.00 |"
    assert lines[-1] == "Runs whose largest share is at least 2 times the smallest: 1 of 2."


def test_a_subspace_never_taught_makes_the_ratio_infinite_and_a_missing_run_is_named(tmp_path):
    run = _run(tmp_path / "r", 0, [("a", "autonomous"), ("b", "policy-teacher")])
    assert "| 0.000 | 1.000 | inf |" in share.share_table([run], ratio=2.0)
    with pytest.raises(SystemExit, match=r"no episodes\.csv"):
        share.share_table([tmp_path / "nothing"], ratio=2.0)

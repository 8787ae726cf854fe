"""docs/make_regime_table.py: one block of rows per start regime, a row per group with the
context it recalled with, cells the mean final error and its Student-t 95 % interval."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pandas as pd
import pytest

from saht.studies.report.statistics import mean_interval

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("make_regime_table", ROOT / "docs" / "make_regime_table.py")
make_regime_table = sys.modules["make_regime_table"] = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(make_regime_table)


def _interval(values: pd.Series) -> tuple[float, float, float, str]:
    """The report's own mean and Student-t interval (what its group_statistics.csv holds)."""
    return (float(values.mean()), *mean_interval(values.to_numpy()))


def _report(sweep: Path, rows: list[tuple[str, int, str, float]], context: dict[str, str]) -> Path:
    """A sweep directory with a report's final_errors.csv and one config.json per run."""
    report = sweep / "report"
    report.mkdir(parents=True)
    frame = pd.DataFrame(rows, columns=["learner", "seed", "subspace", "mean_error"]).assign(
        env="playground", group=lambda f: f["learner"]
    )
    frame.to_csv(report / "final_errors.csv", index=False)
    stats = [
        {"measure": "final_error", "learner": learner, "group": learner, "subspace": subspace, "n": len(part)}
        | dict(zip(("mean", "ci_low", "ci_high", "interval"), _interval(part["mean_error"]), strict=True))
        for (learner, subspace), part in frame.groupby(["learner", "subspace"], sort=False)
    ]
    pd.DataFrame(stats).to_csv(report / "group_statistics.csv", index=False)
    for learner, seed in set(zip(frame["learner"], frame["seed"], strict=True)):
        run = sweep / "runs" / f"playground__{learner}__{seed}__abcd"
        run.mkdir(parents=True)
        params = {"context": context[learner]} if learner in context else {}
        (run / "config.json").write_text(json.dumps({"resolved": {"learner": {"params": params}}}))
    return report


def test_rows_per_regime_with_context_and_intervals(tmp_path, capsys):
    fair = _report(
        tmp_path / "fair",
        [("sagg-riac", s, t, v + s * 0.01) for s in range(3) for t, v in (("robot", 0.1), ("reward", 1.0))]
        + [("chime", s, t, 0.02) for s in range(3) for t in ("robot", "reward")],
        {"sagg-riac": "relative", "chime": "relative"},
    )
    blind = _report(
        tmp_path / "blind", [("sagg-riac", s, t, 0.3) for s in range(2) for t in ("robot", "reward")], {}
    )
    make_regime_table.main([f"reset 10={fair}", f"reset 10={blind}", f"reset 1={fair}"])
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "| regime | learner | context | robot | reward |"
    body = lines[2:]
    assert body[0].startswith("| reset 10 | sagg-riac (n=2) | none | 0.3, constant")  # no context first
    assert body[1].startswith("| reset 10 | sagg-riac (n=3) | relative | 0.11 [0.0852, 0.135]")
    assert body[2].startswith("| reset 10 | chime (n=3) | relative | 0.02, constant")
    assert [b.split(" | ")[0] for b in body[3:]] == ["| reset 1", "| reset 1"]


def test_a_report_directory_without_final_errors_is_refused(tmp_path):
    with pytest.raises(SystemExit):
        make_regime_table.main([f"x={tmp_path}"])
    with pytest.raises(SystemExit):
        make_regime_table.main(["no-equals-sign"])

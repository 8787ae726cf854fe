"""docs/make_verdict_table.py: the declared tests of a report in one compact table, and the
intersection-union verdict per test set over the non-inferiority families."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("make_verdict_table", ROOT / "docs" / "make_verdict_table.py")
make_verdict_table = sys.modules["make_verdict_table"] = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(make_verdict_table)


def _report(tmp_path: Path, rows: list[dict]) -> Path:
    base = {"log10": True, "hedges_g": -1.5, "family_size": 2}
    pd.DataFrame([{**base, **r} for r in rows]).to_csv(tmp_path / "hypotheses.csv", index=False)
    return tmp_path


def _ni(reference: str, subspace: str, verdict: str, p: float) -> dict:
    return {
        "family": f"saht non-inferior to {reference}, w",
        "subspace": subspace,
        "learner": "saht",
        "reference": reference,
        "mean_learner": -2.0,
        "mean_reference": -1.0,
        "p_holm": p,
        "verdict": verdict,
    }


def test_rows_show_geometric_means_and_the_family_filter_keeps_its_families(tmp_path, capsys):
    claim = {**_ni("sagg-riac", "robot", "supported", 0.001), "family": "claim 6, w", "learner": "chime"}
    report = _report(tmp_path, [claim, _ni("chime", "robot", "not supported", 0.3)])
    make_verdict_table.main([str(report), "--family", "claim 6"])
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 3
    assert (
        lines[2] == "| claim 6, w (2) | robot | chime | 0.01 | sagg-riac | 0.1 | -1.50 | 0.001 | supported |"
    )
    with pytest.raises(SystemExit, match="no family matches"):
        make_verdict_table.main([str(report), "--family", "claim 9"])


def test_the_intersection_holds_only_against_every_reference(tmp_path, capsys):
    rows = [_ni("chime", "robot", "supported", 0.01), _ni("sgim-pb", "robot", "supported", 0.02)]
    rows += [_ni("chime", "object1", "supported", 0.01), _ni("sgim-pb", "object1", "not supported", 0.2)]
    rows += [
        _ni("chime", "reward", "untested", float("nan")),
        _ni("sgim-pb", "reward", "untested", float("nan")),
    ]
    make_verdict_table.main([str(_report(tmp_path, rows)), "--intersection", "saht non-inferior to"])
    lines = capsys.readouterr().out.splitlines()[2:]
    assert lines[0] == "| robot | chime, sgim-pb | – | shown |"
    assert lines[1] == "| object1 | chime | sgim-pb (not supported, 0.2) | not shown |"
    assert lines[2].endswith("| untested |")


def test_a_report_without_declared_tests_is_refused(tmp_path):
    with pytest.raises(SystemExit, match=r"no hypotheses\.csv"):
        make_verdict_table.main([str(tmp_path)])

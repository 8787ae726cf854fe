"""docs/export_scores.py: a report's scores.csv, compressed to the same bytes every time."""

from __future__ import annotations

import gzip
import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("export_scores", ROOT / "docs" / "export_scores.py")
export_scores = sys.modules["export_scores"] = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(export_scores)


def test_the_export_decompresses_to_the_report_and_is_reproducible(tmp_path):
    sweep = tmp_path / "sweeps" / "study"
    (sweep / "report").mkdir(parents=True)
    header = "learner,group,world,test_set,seed,budget,budget_unit,measure,value\n"
    text = header + "chime,chime,p,robot,0,10,episodes,final_error,0.5\n"
    (sweep / "report" / "scores.csv").write_text(text)
    first = export_scores.export(sweep, root=tmp_path).read_bytes()
    assert gzip.decompress(first).decode() == text
    assert export_scores.export(sweep, root=tmp_path).read_bytes() == first
    assert (tmp_path / "docs" / "data" / "scores" / "study.csv.gz").is_file()


def test_a_sweep_without_a_report_is_refused(tmp_path):
    with pytest.raises(SystemExit, match="run saht report"):
        export_scores.export(tmp_path, root=tmp_path)

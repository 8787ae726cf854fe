"""docs/check_run_order.py: a run counts for declared hypotheses only if it ran, from a clean
checkout, at a commit descending from the one that declared them."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("check_run_order", ROOT / "docs" / "check_run_order.py")
check_run_order = sys.modules["check_run_order"] = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(check_run_order)


def _commit(repo: Path, message: str) -> str:
    git = ["git", "-c", "user.name=t", "-c", "user.email=t@t", "-C", str(repo)]
    subprocess.run([*git, "add", "-A"], check=True)
    subprocess.run([*git, "commit", "-qm", message, "--allow-empty"], check=True)
    return subprocess.run([*git, "rev-parse", "HEAD"], capture_output=True, text=True).stdout.strip()


def _run(sweep: Path, name: str, commit: str | None, modified: bool | None = False) -> None:
    run = sweep / "runs" / name
    run.mkdir(parents=True)
    provenance = {"commit": commit, "src_modified": modified}
    (run / "summary.json").write_text(json.dumps({"provenance": provenance}))


@pytest.fixture
def repo(tmp_path, monkeypatch):
    subprocess.run(["git", "init", "-q", str(tmp_path / "repo")], check=True)
    repo = tmp_path / "repo"
    before = _commit(repo, "before the hypotheses")
    (repo / "docs" / "hypotheses").mkdir(parents=True)
    (repo / "docs" / "hypotheses" / "study.json").write_text('{"hypotheses": []}')
    declared = _commit(repo, "hypotheses")
    after = _commit(repo, "runs")
    monkeypatch.setattr(check_run_order, "ROOT", repo)
    return {"before": before, "declared": declared, "after": after, "tmp": tmp_path}


def test_runs_after_the_declaration_count_and_earlier_ones_do_not(repo, capsys):
    sweep = repo["tmp"] / "sweeps" / "study"
    _run(sweep, "a", repo["declared"])
    _run(sweep, "b", repo["after"])
    assert check_run_order.main([str(sweep)]) == 0
    assert "2 runs" in capsys.readouterr().out
    _run(sweep, "c", repo["before"])
    _run(sweep, "d", repo["after"], modified=True)
    _run(sweep, "e", None, modified=None)
    assert check_run_order.main([str(sweep)]) == 1
    out = capsys.readouterr().out
    assert "3 runs do not count" in out and "c: ran at" in out
    assert "d: src/ had uncommitted changes" in out and "e: no provenance.commit" in out


def test_a_directory_without_hypotheses_is_exploratory_and_needs_a_clean_checkout(repo, capsys):
    sweep = repo["tmp"] / "sweeps" / "other"
    _run(sweep, "a", repo["before"])
    assert check_run_order.main([str(sweep)]) == 0
    assert "exploratory" in capsys.readouterr().out


def test_an_uncommitted_hypotheses_file_or_an_empty_directory_is_refused(repo):
    (check_run_order.ROOT / "docs" / "hypotheses" / "late.json").write_text("[]")
    sweep = repo["tmp"] / "sweeps" / "late"
    _run(sweep, "a", repo["after"])
    with pytest.raises(SystemExit, match="not committed"):
        check_run_order.main([str(sweep)])
    (repo["tmp"] / "sweeps" / "empty").mkdir()
    with pytest.raises(SystemExit, match="no finished run"):
        check_run_order.main([str(repo["tmp"] / "sweeps" / "empty")])

"""docs/campaign.sh names every sweep behind the docs: each sweep file it runs exists, every
directory with declared hypotheses is among its directories, and every fair sweep file is run."""

from __future__ import annotations

import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _listing() -> list[list[str]]:
    out = subprocess.run(
        ["bash", str(ROOT / "docs" / "campaign.sh"), "--list"], capture_output=True, text=True, check=True
    ).stdout
    return [line.split() for line in out.splitlines() if line.strip()]


def test_every_sweep_file_of_the_campaign_exists():
    specs = [words[1] for words in _listing() if words[1] != "shares"]
    assert specs and [s for s in specs if not (ROOT / s).is_file()] == []


def test_every_declared_hypotheses_file_names_a_campaign_directory():
    directories = {words[0].removeprefix("sweeps/") for words in _listing()}
    declared = {p.stem for p in (ROOT / "docs" / "hypotheses").glob("*.json")}
    assert declared and declared <= directories


def test_every_fair_sweep_file_is_run():
    run = {Path(words[1]).name for words in _listing() if words[1] != "shares"}
    fair = {p.name for p in (ROOT / "examples" / "sweeps").glob("*-fair*.json")}
    assert fair <= run

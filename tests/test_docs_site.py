"""The documentation site: every page of docs/ is in mkdocs.yml's navigation, and
``mkdocs build --strict`` (no broken link, no unresolved API reference) passes where the
``docs`` extra is installed (CI installs it)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_every_docs_page_is_in_the_navigation():
    nav = re.findall(r":\s*([\w/.-]+\.md)\s*$", (ROOT / "mkdocs.yml").read_text(), re.MULTILINE)
    pages = sorted(str(p.relative_to(ROOT / "docs")) for p in (ROOT / "docs").rglob("*.md"))
    assert sorted(nav) == pages


def test_citation_names_the_source_paper():
    text = (ROOT / "CITATION.cff").read_text()
    assert "preferred-citation:" in text
    assert (
        "Learning Sequences of Policies by using an Intrinsically Motivated Learner and a Task Hierarchy"
        in text
    )
    for author in ("Duminy", "Manoury", "Nguyen", "Buche", "Duhaut"):
        assert f"family-names: {author}" in text


def test_the_site_builds_strictly(tmp_path):
    pytest.importorskip("mkdocs")
    pytest.importorskip("mkdocstrings_handlers.python")
    pytest.importorskip("material")
    site = tmp_path / "site"
    done = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(site)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    reference = (site / "reference" / "runs" / "index.html").read_text()
    assert "run_experiment" in reference and "RunConfig" in reference  # generated from the docstrings
    assert (site / "python-api" / "index.html").is_file()

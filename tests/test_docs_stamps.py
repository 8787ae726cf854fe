"""The stamps of the docs' measured tables have their form (docs/check_stamps.py checks their
commits where the repository's history is present)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("check_stamps", ROOT / "docs" / "check_stamps.py")
check_stamps = sys.modules["check_stamps"] = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(check_stamps)


def test_every_stamp_in_the_docs_has_the_stamp_form():
    pages = [str(p.relative_to(ROOT)) for p in (ROOT / "docs").rglob("*.md")]
    assert [(page, bad) for page in pages for bad in check_stamps.malformed_stamps(page)] == []


def test_every_table_of_the_results_page_is_stamped():
    found = check_stamps.tables("docs/results.md")
    assert found and [t.line for t in found if not t.stamp] == []


def test_no_measured_page_keeps_a_table_from_older_code():
    pages = check_stamps.PAGES
    older = [
        (t.page, t.line)
        for p in pages
        for t in check_stamps.tables(p)
        if t.before.startswith(check_stamps.OLDER)
    ]
    assert older == []


def test_the_form_is_a_commit_and_a_command():
    good = "<!-- produced at 0123abcd by: python docs/make_cross_table.py sweeps/common -->"
    assert check_stamps.STAMP.match(good)["commit"] == "0123abcd"
    for bad in (
        "<!-- produced at HEAD by: make -->",
        "<!-- produced at 0123abcd -->",
        "<!-- produced at 0123abcd by:  -->",
        "<!--produced at 0123abcd by: make-->",
    ):
        assert not check_stamps.STAMP.match(bad), bad


def test_tables_are_found_with_what_precedes_them(tmp_path, monkeypatch):
    page = tmp_path / "docs" / "p.md"
    page.parent.mkdir()
    page.write_text(
        "# t\n\n<!-- produced at abc1234 by: make t -->\n\n| a | b |\n|---|---|\n| 1 | 2 |\n\n"
        "<!-- produced at nothex by: x -->\n| c |\n|---|\n"
    )
    monkeypatch.setattr(check_stamps, "ROOT", tmp_path)
    first, second = check_stamps.tables("docs/p.md")
    assert first.stamp["command"] == "make t" and first.line == 5
    assert second.stamp is None
    assert check_stamps.malformed_stamps("docs/p.md") == [(9, "<!-- produced at nothex by: x -->")]


def test_tables_with_spaced_delimiter_rows_are_found(tmp_path, monkeypatch):
    """``saht report`` writes ``| --- |`` delimiter rows; such a table needs its stamp too."""
    page = tmp_path / "docs" / "p.md"
    page.parent.mkdir()
    page.write_text("| a | b |\n| --- | :---: |\n| 1 | 2 |\n\nno table | here\n--- | ---\n")
    monkeypatch.setattr(check_stamps, "ROOT", tmp_path)
    (found,) = check_stamps.tables("docs/p.md")
    assert found.line == 1 and found.stamp is None

"""docs/verify_tables.py finds stamped tables and checks them against what their command produces."""

import importlib.util
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "docs"))
_spec = importlib.util.spec_from_file_location("verify_tables", ROOT / "docs" / "verify_tables.py")
verify = sys.modules["verify_tables"] = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(verify)

PAGE = """# Results

<!-- produced at 0123abc by: python docs/make_x.py sweeps/a/runs/r_? -->

| learner | error |
|---|---:|
| sgim-pb | 0.1 |

Text between.

| reference | table |
|---|---|
| not | stamped |
"""


def test_only_tables_under_a_stamp_are_collected_with_their_rows(tmp_path, monkeypatch):
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "page.md").write_text(PAGE)
    monkeypatch.setattr(verify.check_stamps, "ROOT", tmp_path)
    (table,) = verify.stamped_tables(("docs/page.md",))
    assert table.command == "python docs/make_x.py sweeps/a/runs/r_?"
    assert table.line == 5
    assert table.rows == ("| learner | error |", "|---|---:|", "| sgim-pb | 0.1 |")


def test_a_table_must_appear_as_consecutive_lines():
    rows = ("| a |", "|---|", "| 1 |")
    assert verify.contains_block("text\n| a |\n|---|\n| 1 |\nmore", rows)
    assert not verify.contains_block("| a |\n|---|\n| 2 |\n| 1 |", rows)


def test_globs_expand_in_the_sweeps_directory_and_scripts_run_from_this_checkout(tmp_path):
    for name in ("r_1", "r_2", "r_10"):
        (tmp_path / "sweeps" / "a" / "runs" / name).mkdir(parents=True)
    argv = verify._expanded(["python", "docs/make_x.py", "sweeps/a/runs/r_?"], tmp_path)
    assert argv[2:] == ["sweeps/a/runs/r_1", "sweeps/a/runs/r_2"]
    runnable = verify._runnable(argv)
    assert runnable[0] == sys.executable and runnable[1] == str(ROOT / "docs" / "make_x.py")
    assert verify._runnable(["saht", "report", "d"])[1:] == ["-m", "saht.cli", "report", "d"]


def test_restamp_rewrites_only_the_stamps_of_unchanged_tables(tmp_path, monkeypatch):
    (tmp_path / "docs").mkdir()
    page = PAGE + "\n<!-- produced at 0123abc by: python docs/make_y.py -->\n\n| b |\n|---|\n| 2 |\n"
    (tmp_path / "docs" / "page.md").write_text(page)
    monkeypatch.setattr(verify.check_stamps, "ROOT", tmp_path)
    first, _ = verify.stamped_tables(("docs/page.md",))
    assert verify.restamp([first], "fedcba9") == 1
    text = (tmp_path / "docs" / "page.md").read_text()
    assert "<!-- produced at fedcba9 by: python docs/make_x.py sweeps/a/runs/r_? -->" in text
    assert "<!-- produced at 0123abc by: python docs/make_y.py -->" in text
    assert text.replace("fedcba9", "0123abc") == page
    assert verify.restamp([first], "fedcba9") == 0

"""Regenerate every stamped table of the docs from its sweeps and check that it is unchanged.

A stamp ``<!-- produced at COMMIT by: COMMAND -->`` names the command that regenerates the table
below it from its sweep directory (``docs/check_stamps.py`` checks the commit). This script runs
each command, in a directory that holds those sweeps (``--in``, where ``sweeps/NAME`` are the
``--out`` directories of the sweeps of ``docs/reproduce.md``), and checks that the table appears,
line for line, in what the command produced: the output of a ``python ...`` command, or the
``report.md`` that ``saht report DIR`` writes into ``DIR/report``::

    python docs/verify_tables.py --in ~/runs                 # every stamped table
    python docs/verify_tables.py --in ~/runs --only sweeps/yumi-matched
    python docs/verify_tables.py --in ~/runs --restamp       # same tables: stamp them with HEAD

``--restamp`` rewrites the stamp of every table found unchanged to HEAD's commit: HEAD's
``src/`` regenerated it. It refuses when ``src/`` has changes that are not committed.

Tables stamped with a benchmark (``python benchmarks/...``) are timings, which differ from run to
run: they are listed and not rerun. Exit status 1 when a table is not found (it lists them), 0
when every one checked is.
"""

from __future__ import annotations

import argparse
import shlex
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import check_stamps
from check_stamps import PAGES, ROOT

#: Commands that time the code (CPU seconds differ from run to run): listed, never rerun.
TIMING = "benchmarks/"


@dataclass(frozen=True)
class StampedTable:
    """A table of a docs page with the command its stamp names."""

    page: str
    line: int
    command: str
    rows: tuple[str, ...]


def stamped_tables(pages: tuple[str, ...] = PAGES) -> list[StampedTable]:
    """Every table of ``pages`` that a stamp precedes (:func:`check_stamps.tables`), with its rows."""
    found = []
    for page in pages:
        lines = (check_stamps.ROOT / page).read_text().split("\n")
        for table in check_stamps.tables(page):
            if table.stamp:
                start = table.line - 1
                end = next((j for j in range(start, len(lines)) if not lines[j].startswith("|")), len(lines))
                found.append(StampedTable(page, table.line, table.stamp["command"], tuple(lines[start:end])))
    return found


def _expanded(argv: list[str], workdir: Path) -> list[str]:
    """``argv`` with its glob patterns expanded in ``workdir``, as the shell would."""
    out = []
    for arg in argv:
        matches = (
            sorted(str(p.relative_to(workdir)) for p in workdir.glob(arg)) if "?" in arg or "*" in arg else []
        )
        out += matches or [arg]
    return out


def _runnable(argv: list[str]) -> list[str]:
    """``saht ...`` and ``python ...`` under this interpreter; the docs' scripts from this checkout."""
    if argv[0] == "saht":
        return [sys.executable, "-m", "saht.cli", *argv[1:]]
    if argv[0] == "python":
        return [sys.executable, *(str(ROOT / a) if a.startswith("docs/") else a for a in argv[1:])]
    return argv


def produced_text(command: str, workdir: Path, cache: dict[str, str]) -> str:
    """What ``command`` produces, run in ``workdir`` (each command once; docs scripts from here)."""
    if command not in cache:
        argv = _expanded(shlex.split(command), workdir)
        done = subprocess.run(_runnable(argv), cwd=workdir, capture_output=True, text=True)
        if done.returncode != 0:
            raise SystemExit(f"{command!r} failed in {workdir}:\n{done.stderr.strip()}")
        text = done.stdout
        if argv[:2] == ["saht", "report"]:
            text = (workdir / argv[2] / "report" / "report.md").read_text()
        cache[command] = text
    return cache[command]


def contains_block(text: str, rows: tuple[str, ...]) -> bool:
    """Whether ``rows`` appear in ``text`` as consecutive lines."""
    lines = text.split("\n")
    n = len(rows)
    return any(tuple(lines[i : i + n]) == rows for i in range(len(lines) - n + 1))


def head_commit() -> str:
    """HEAD's short commit; refuses when ``src/`` differs from it (HEAD would not name the code
    that regenerated the tables)."""
    dirty = subprocess.run(
        ["git", "-C", str(ROOT), "status", "--porcelain", "--", "src"], capture_output=True, text=True
    ).stdout
    if dirty.strip():
        raise SystemExit("--restamp: src/ has uncommitted changes; commit them first")
    done = subprocess.run(
        ["git", "-C", str(ROOT), "rev-parse", "--short=7", "HEAD"], capture_output=True, text=True
    )
    return done.stdout.strip()


def restamp(tables: list[StampedTable], commit: str) -> int:
    """Rewrite the stamps of ``tables`` (found unchanged) to ``commit``; the number rewritten."""
    changed = 0
    for page in sorted({t.page for t in tables}):
        path = check_stamps.ROOT / page
        lines = path.read_text().split("\n")
        for table in (t for t in tables if t.page == page):
            i = next(j for j in range(table.line - 2, -1, -1) if lines[j].strip())
            stamp = check_stamps.STAMP.match(lines[i].strip())
            if stamp is None or stamp["command"] != table.command:
                raise SystemExit(f"{page}:{table.line}: the stamp moved while the tables were checked")
            new = f"<!-- produced at {commit} by: {table.command} -->"
            changed += lines[i] != new
            lines[i] = new
        path.write_text("\n".join(lines))
    return changed


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--in", dest="workdir", type=Path, required=True, help="holds sweeps/NAME")
    parser.add_argument("--only", help="check only the stamps whose command contains this text")
    parser.add_argument("--restamp", action="store_true", help="stamp the tables found unchanged with HEAD")
    args = parser.parse_args(argv)
    commit = head_commit() if args.restamp else None
    cache: dict[str, str] = {}
    missing = 0
    same = []
    for table in stamped_tables():
        if args.only and args.only not in table.command:
            continue
        if TIMING in table.command:
            print(f"{table.page}:{table.line}: a timing, not rerun ({table.command})")
            continue
        found = contains_block(produced_text(table.command, args.workdir, cache), table.rows)
        missing += not found
        same += [table] if found else []
        print(f"{table.page}:{table.line}: {'same' if found else 'NOT FOUND'} ({table.command})")
    if commit is not None:
        print(f"{restamp(same, commit)} stamps rewritten to {commit}")
    return 1 if missing else 0


if __name__ == "__main__":
    sys.exit(main())

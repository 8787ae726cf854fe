"""Check the stamps of the measured tables in the docs.

A table of measured numbers is preceded by its stamp, the commit whose ``src/`` produced it and
the command that regenerates it from its sweep::

    <!-- produced at 0123abc by: python docs/make_cross_table.py sweeps/common -->

or, until it is regenerated, by a visible note that it comes from older code (a line starting
``> **Older code.**``). This script lists every table of the results pages with what precedes
it and checks each stamp: well formed and its commit an ancestor of HEAD. A stamp whose commit's
``src/`` differs from HEAD's (``git diff --quiet COMMIT HEAD -- src``) marks a table from older
code, as the visible note does: the table was measured, but not on the code of HEAD. It needs the
repository's history, so the test suite checks only the stamps' form
(``tests/test_docs_stamps.py``).

    python docs/check_stamps.py            # exit 1 if a stamp is wrong (malformed, not an ancestor)
    python docs/check_stamps.py --strict   # also exit 1 if a table is from older code
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: The pages whose tables are measurements (other pages' tables are reference tables).
PAGES = (
    "docs/results.md",
    "docs/chime.md",
    "docs/saht.md",
    "docs/paper-claims.md",
    "docs/reproduce.md",
    "docs/modular.md",
    "docs/sac-her.md",
    *sorted(str(p.relative_to(ROOT)) for p in (ROOT / "docs" / "environments").glob("*.md")),
)
STAMP = re.compile(r"^<!-- produced at (?P<commit>[0-9a-f]{7,40}) by: (?P<command>\S.*?) -->$")
OLDER = "> **Older code.**"
#: A table's delimiter row, ``|---|`` or ``| --- |`` (alignment colons allowed).
DELIMITER = re.compile(r"^\|\s*:?-")


@dataclass(frozen=True)
class Table:
    """A Markdown table of a page and the line that precedes it (blank lines skipped)."""

    page: str
    line: int
    before: str

    @property
    def stamp(self) -> re.Match | None:
        """The stamp before the table, if it is one."""
        return STAMP.match(self.before)


def tables(page: str) -> list[Table]:
    """Every table of ``page`` (a header row followed by a delimiter row, ``|---|`` or ``| --- |``)."""
    lines = (ROOT / page).read_text().split("\n")
    found = []
    for i, line in enumerate(lines[:-1]):
        if (
            line.startswith("|")
            and DELIMITER.match(lines[i + 1])
            and (i == 0 or not lines[i - 1].startswith("|"))
        ):
            before = next((text for text in reversed(lines[:i]) if text.strip()), "")
            found.append(Table(page, i + 1, before.strip()))
    return found


def malformed_stamps(page: str) -> list[tuple[int, str]]:
    """Lines of ``page`` that mention a stamp but are not of its form."""
    lines = (ROOT / page).read_text().split("\n")
    return [
        (i + 1, t)
        for i, t in enumerate(lines)
        if "produced at" in t and t.startswith("<!--") and not STAMP.match(t)
    ]


def _git(*args: str) -> int:
    return subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True).returncode


def stamp_problem(commit: str) -> str | None:
    """Why a stamp's commit cannot carry the table at all (None when it can)."""
    if _git("merge-base", "--is-ancestor", commit, "HEAD") != 0:
        return f"{commit} is not an ancestor of HEAD"
    return None


def stamp_is_older(commit: str) -> bool:
    """Whether ``src/`` at the stamp's commit differs from HEAD's (the table is from older code)."""
    return _git("diff", "--quiet", commit, "HEAD", "--", "src") != 0


def main(argv: list[str] | None = None) -> int:
    """Print every measured table's status; the exit status says whether they all hold."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--strict", action="store_true", help="every table must carry a valid stamp")
    args = parser.parse_args(argv)
    wrong = 0
    for page in PAGES:
        for line, text in malformed_stamps(page):
            print(f"{page}:{line}: malformed stamp: {text}")
            wrong += 1
        for table in tables(page):
            if table.stamp:
                commit = table.stamp["commit"]
                problem = stamp_problem(commit)
                if problem is None and stamp_is_older(commit):
                    status = f"stamped at {commit}, older code (src/ differs from HEAD's), to be regenerated"
                    wrong += args.strict
                else:
                    status = problem or f"stamped at {commit}"
                    wrong += problem is not None
            elif table.before.startswith(OLDER):
                status = "older code, to be regenerated"
                wrong += args.strict
            else:
                status = "not stamped (a reference table, or missing its stamp)"
            print(f"{page}:{table.line}: {status}")
    return 1 if wrong else 0


if __name__ == "__main__":
    sys.exit(main())

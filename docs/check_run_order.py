"""Whether the runs behind the docs were made after their hypotheses were declared.

Every sweep directory ``sweeps/NAME`` whose report tests declared hypotheses has the file
``docs/hypotheses/NAME.json``. A run may count for those hypotheses only if it ran from a
git checkout (its ``summary.json`` records ``provenance.commit``), with ``src/`` as committed
(``src_modified: false``), at a commit that has the hypotheses file's first commit among its
ancestors. This script checks every finished run of each directory given::

    python docs/check_run_order.py sweeps/playground-fair-reset10 sweeps/yumi-table-fair ...

It prints one line per directory (the runs checked, the hypotheses commit, the commits the runs
recorded) and every run that breaks the rule; the exit status is 1 when one does. A directory
without a hypotheses file is exploratory: its runs are only checked for a clean checkout.
"""

from __future__ import annotations

import argparse
import functools
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _git(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, check=False)


def declared_at(name: str) -> str | None:
    """The first commit that added ``docs/hypotheses/NAME.json`` (None: no such file)."""
    path = f"docs/hypotheses/{name}.json"
    if not (ROOT / path).is_file():
        return None
    found = _git("log", "--diff-filter=A", "--format=%H", "--", path).stdout.split()
    if not found:
        raise SystemExit(f"{path} is not committed: commit the hypotheses before the runs")
    return found[-1]


@functools.cache
def is_ancestor(older: str, newer: str) -> bool:
    """Whether commit ``older`` is ``newer`` or one of its ancestors (asked of git once per
    pair: a sweep's runs share a few commits)."""
    return _git("merge-base", "--is-ancestor", older, newer).returncode == 0


def run_faults(summary: dict, hypotheses: str | None) -> str | None:
    """Why one run cannot count (None: it can)."""
    provenance = summary.get("provenance") or {}
    commit = provenance.get("commit")
    if not commit:
        return "no provenance.commit (not run from a git checkout, or before it was recorded)"
    if provenance.get("src_modified") is not False:
        return f"src/ had uncommitted changes (src_modified: {provenance.get('src_modified')})"
    if hypotheses is not None and not is_ancestor(hypotheses, commit):
        return f"ran at {commit[:10]}, which does not descend from the hypotheses' {hypotheses[:10]}"
    return None


def check_directory(sweep_dir: Path) -> tuple[str, list[str]]:
    """The directory's summary line and its faulty runs (``RUN: why``)."""
    runs = sorted((sweep_dir / "runs").glob("*/summary.json"))
    if not runs:
        raise SystemExit(f"{sweep_dir}: no finished run under runs/ (is it a sweep's --out?)")
    hypotheses = declared_at(sweep_dir.name)
    faults, commits = [], set()
    for path in runs:
        summary = json.loads(path.read_text())
        commits.add(((summary.get("provenance") or {}).get("commit") or "none")[:10])
        why = run_faults(summary, hypotheses)
        if why:
            faults.append(f"  {path.parent.name}: {why}")
    declared = f"hypotheses at {hypotheses[:10]}" if hypotheses else "no hypotheses file (exploratory)"
    line = f"{sweep_dir}: {len(runs)} runs, {declared}, run at {', '.join(sorted(commits))}"
    return line, faults


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweep_dirs", nargs="+", type=Path)
    args = parser.parse_args(argv)
    bad = 0
    for sweep_dir in args.sweep_dirs:
        line, faults = check_directory(sweep_dir)
        print(line + (f": {len(faults)} runs do not count" if faults else ": in order"))
        for fault in faults:
            print(fault)
        bad += len(faults)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())

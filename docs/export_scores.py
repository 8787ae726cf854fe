"""The per-seed exports behind the docs: each sweep's long table of scores, compressed, in the
repository, so that a reader can re-analyse the published numbers without rerunning a sweep.

    saht report sweeps/NAME ...          # writes sweeps/NAME/report/scores.csv
    python docs/export_scores.py sweeps/NAME ...

writes ``docs/data/scores/NAME.csv.gz`` for every directory given (gzip level 9 with no
timestamp or name in its header, so that the same report gives the same bytes) and prints each
file's size. The columns are those of ``scores.csv`` (docs/protocol.md, "Export and
provenance"): ``learner, group, world, test_set, seed, budget, budget_unit, measure, value``.
"""

from __future__ import annotations

import argparse
import gzip
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXPORTS = Path("docs") / "data" / "scores"


def export(sweep_dir: Path, root: Path = ROOT) -> Path:
    """Compress ``SWEEP_DIR/report/scores.csv`` to ``docs/data/scores/NAME.csv.gz``."""
    scores = sweep_dir / "report" / "scores.csv"
    if not scores.is_file():
        raise SystemExit(f"{sweep_dir}: no report/scores.csv (run saht report {sweep_dir} first)")
    target = root / EXPORTS / f"{sweep_dir.resolve().name}.csv.gz"
    target.parent.mkdir(parents=True, exist_ok=True)
    with open(target, "wb") as raw, gzip.GzipFile(filename="", mode="wb", fileobj=raw, mtime=0) as out:
        out.write(scores.read_bytes())
    return target


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweep_dirs", nargs="+", type=Path)
    for sweep_dir in parser.parse_args(argv).sweep_dirs:
        target = export(sweep_dir)
        print(f"{target.relative_to(ROOT)}: {target.stat().st_size / 1024:.0f} KiB")


if __name__ == "__main__":
    main()

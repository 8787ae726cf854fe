"""What each sweep behind the docs cost: its runs, and the CPU and wall time they recorded.

Every finished run writes ``summary.json`` with its own ``cpu_seconds`` (the run's process, start-up
to final state) and ``wall_seconds``. This script sums them per sweep directory, so that a reader
knows what rerunning a table takes before starting it. A sweep's wall time on W workers is about
its runs' wall time divided by W (the runs are independent); the docs quote the measured one::

    python docs/sweep_costs.py sweeps/yumi-matched sweeps/playground-matched ...

One Markdown row per directory: the learners and seeds found, the runs, the CPU time summed over
runs, the CPU time of one run (min-max), and the runs' wall time summed.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

COLUMNS = ("sweep", "learners", "seeds", "runs", "CPU, all runs", "CPU per run", "run wall, summed")


def run_summaries(sweep_dir: Path) -> list[dict]:
    """The ``summary.json`` of every finished run under ``sweep_dir/runs`` (symlinks followed)."""
    runs = sweep_dir / "runs"
    if not runs.is_dir():
        raise SystemExit(f"{sweep_dir}: no runs/ directory (is it a sweep's --out?)")
    return [json.loads(p.read_text()) for p in sorted(runs.glob("*/summary.json"))]


def _seeds(seeds: list[int]) -> str:
    """``0-9`` for a contiguous range, else the seeds joined by commas."""
    unique = sorted(set(seeds))
    if unique == list(range(unique[0], unique[-1] + 1)) and len(unique) > 1:
        return f"{unique[0]}-{unique[-1]}"
    return ",".join(map(str, unique))


def _duration(seconds: float) -> str:
    """Seconds as ``1 h 05 min``, ``12 min`` or ``40 s``."""
    if seconds >= 3600:
        return f"{int(seconds // 3600)} h {int(seconds % 3600 // 60):02d} min"
    if seconds >= 60:
        return f"{seconds / 60:.0f} min"
    return f"{seconds:.0f} s"


def cost_row(sweep_dir: Path) -> list[str]:
    """One table row: what the finished runs of ``sweep_dir`` are and what they cost."""
    summaries = run_summaries(sweep_dir)
    if not summaries:
        raise SystemExit(f"{sweep_dir}: no finished run (no runs/*/summary.json)")
    cpu = [s["cpu_seconds"] for s in summaries]
    learners = sorted({s["learner"] for s in summaries})
    return [
        sweep_dir.name,
        ", ".join(learners),
        _seeds([s["seed"] for s in summaries]),
        str(len(summaries)),
        _duration(sum(cpu)),
        f"{min(cpu):.0f}-{max(cpu):.0f} s",
        _duration(sum(s["wall_seconds"] for s in summaries)),
    ]


def cost_table(sweep_dirs: list[Path]) -> str:
    """The Markdown table of :func:`cost_row` for every directory, in the order given."""
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    lines += ["| " + " | ".join(cost_row(d)) + " |" for d in sweep_dirs]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweep_dirs", nargs="+", type=Path, help="sweep directories (--out of saht sweep)")
    args = parser.parse_args(argv)
    sys.stdout.write(cost_table(args.sweep_dirs) + "\n")


if __name__ == "__main__":
    main()

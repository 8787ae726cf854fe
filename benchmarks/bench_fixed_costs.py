"""What every saht process pays before and after its work: imports, and a sweep of short runs.

Each command runs as a subprocess, timed from outside (its own CPU time, and that of the processes
it waited for, from ``os.wait4``): ``import saht``, ``import saht.cli``, ``saht --help``, and a
``saht sweep`` of ``--runs`` short runs on one local Dask worker (the 3-joint arm, ``--episodes``
each, so that the fixed costs of a run — its imports, numba's kernels, its figures — weigh most),
with its figures (the default) and with ``--no-figures``. CPU-s per run is the sweep's CPU over
its runs. With ``--baseline REV`` (a commit built by ``benchmarks/baseline.py``) or
``--baseline-src DIR`` (a source tree run by this interpreter through ``PYTHONPATH``, e.g. a
``git archive`` of a commit) the same commands run under it, interleaved, and the table gives
current / baseline (a baseline without ``--no-figures`` is timed with its figures).

    python benchmarks/bench_fixed_costs.py [--runs 40] [--episodes 100] [--repeats 3]
                                           [--baseline REV | --baseline-src DIR] [--skip-sweep]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
from pathlib import Path

from baseline import add_baseline_arguments, baseline_python, child_usage, scratch_dir

CLI = "import sys; from saht.cli import main; sys.exit(main(sys.argv[1:]))"
IMPORTS = {
    "import saht": ["-c", "import saht"],
    "import saht.cli": ["-c", "import saht.cli"],
    "saht --help": ["-c", CLI, "--help"],
}


def sweep_args(runs: int, episodes: int, out: Path) -> list[str]:
    """``saht sweep`` of ``runs`` short runs (one learner, ``runs`` seeds) on one worker."""
    return [
        *("-c", CLI, "sweep", "--env", "simple-arm", "--env-config", "low_dimensional"),
        *("--learners", "sagg-riac", "--seeds", f"0-{runs - 1}", "--episodes", str(episodes)),
        *("--eval-every", str(max(1, episodes // 2)), "--workers", "1", "--no-progress", "--out", str(out)),
    ]


class Side:
    """One checkout to time: an interpreter, and the source tree it imports (None: its own)."""

    def __init__(self, python: Path, src: Path | None = None) -> None:
        self.python, self.src = python, src

    def env(self) -> dict[str, str] | None:
        if self.src is None:
            return None
        return {**os.environ, "PYTHONPATH": str(self.src)}

    def cpu(self, args: list[str]) -> float:
        return child_usage([str(self.python), *args], env=self.env()).cpu


def _cases(args: argparse.Namespace, scratch: Path, sides: dict[str, Side]) -> dict[str, object]:
    """Case name -> function of (side label, repeat) giving the command's arguments (a side
    whose ``saht sweep`` has no ``--no-figures`` runs that case with its figures)."""
    _knows = {label: _knows_no_figures(side) for label, side in sides.items()}
    cases: dict[str, object] = {name: (lambda label, i, a=a: a) for name, a in IMPORTS.items()}
    if not args.skip_sweep:

        def sweep(label: str, i: int, kind: str = "figures") -> list[str]:
            """A sweep into a new directory (none of its runs skipped)."""
            extra = ["--no-figures"] if kind == "no-figures" and _knows[label] else []
            return [*sweep_args(args.runs, args.episodes, scratch / f"{label}-{kind}-{i}"), *extra]

        cases[f"sweep of {args.runs} runs"] = sweep
        cases[f"sweep of {args.runs} runs, --no-figures"] = lambda label, i: sweep(label, i, "no-figures")
    return cases


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=40, help="short runs in the sweep (default 40)")
    parser.add_argument("--episodes", type=int, default=100, help="episodes per run (default 100)")
    parser.add_argument("--baseline-src", type=Path, help="a baseline source tree (PYTHONPATH)")
    parser.add_argument("--skip-sweep", action="store_true", help="time the imports only")
    add_baseline_arguments(parser)
    args = parser.parse_args()
    sides = {"current": Side(Path(sys.executable))}
    if args.baseline:
        python = baseline_python(args.baseline, args.baseline_dir, args.baseline_venv)
        sides = {"baseline": Side(python), **sides}
    elif args.baseline_src:
        sides = {"baseline": Side(Path(sys.executable), args.baseline_src.resolve()), **sides}
    scratch = scratch_dir()
    labels = list(sides)
    print("| command | " + " | ".join(f"{k} CPU-s" for k in labels) + " | current / baseline | per run |")
    print("|---|" + "---:|" * len(labels) + "---:|---:|")
    for name, argv_of in _cases(args, scratch, sides).items():
        times: dict[str, list[float]] = {label: [] for label in labels}
        for i in range(args.repeats):
            for label, side in sides.items():
                times[label].append(side.cpu(argv_of(label, i)))
                print(f"  {name} [{i + 1}/{args.repeats}] {label}: {times[label][-1]:.2f}", file=sys.stderr)
        medians = {label: statistics.median(t) for label, t in times.items()}
        ratio = "-"
        if "baseline" in times:
            pairs = [c / b for c, b in zip(times["current"], times["baseline"], strict=True)]
            ratio = f"{statistics.median(pairs):.3f} ({min(pairs):.3f}-{max(pairs):.3f})"
        per_run = f"{medians['current'] / args.runs:.3f}" if name.startswith("sweep") else "-"
        cells = " | ".join(f"{medians[label]:.2f}" for label in labels)
        print(f"| {name} | {cells} | {ratio} | {per_run} |", flush=True)


def _knows_no_figures(side: Side) -> bool:
    """Whether that checkout's ``saht sweep`` takes ``--no-figures``."""
    import subprocess

    done = subprocess.run(
        [str(side.python), "-c", CLI, "sweep", "--help"], env=side.env(), capture_output=True, text=True
    )
    return "--no-figures" in done.stdout


if __name__ == "__main__":
    main()

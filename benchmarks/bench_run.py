"""Whole ``saht run`` commands: CPU time and peak memory, against a baseline commit side by side.

Each case is one CLI run (imports, teachers, learning, evaluation, outputs and figures), timed as
a subprocess (its own CPU time and ``ru_maxrss``). With ``--baseline REV`` every case runs under
both that commit's interpreter and this checkout's, interleaved, and the table gives
current / baseline ratios (median and range over the pairs) beside issue 21's target, whether the
current checkout's runs (one seed) are byte-identical to each other (``repeatable``), and whether
they are byte-identical to the baseline's (``as baseline``: "no" is expected against a commit
before issue 21's tie orders).

    python benchmarks/bench_run.py --baseline e5c4df3 [--cases arm-sagg-riac,arm-random-goal,
                                   yumi-sgim-pb,playground-chime] [--episodes N] [--repeats 3]
"""

from __future__ import annotations

import argparse
import csv
import filecmp
import statistics
import sys
from pathlib import Path

from baseline import add_baseline_arguments, baseline_python, child_usage, ratio_summary, scratch_dir

CASES = {
    "arm-sagg-riac": ("--env simple-arm --env-config high_dimensional --learner sagg-riac", 40000),
    "arm-random-goal": ("--env simple-arm --env-config high_dimensional --learner random-goal", 40000),
    "yumi-sgim-pb": ("--env yumi-table --learner sgim-pb", 5000),
    "playground-chime": ("--env playground --learner chime", 5000),
    "playground-saht": ("--env playground --learner saht", 5000),
    "arm-im-pb": ("--env simple-arm --env-config low_dimensional --learner im-pb", 20000),
}
#: Issue 21's targets: whole-run CPU time, current / e5c4df3, at the cases' default episodes.
TARGETS = {"arm-sagg-riac": 0.5, "arm-random-goal": 0.5, "yumi-sgim-pb": 0.5, "playground-chime": 0.33}
RESULT_FILES = ("evaluation.csv", "episodes.csv", "chosen_lengths.csv", "models.json")


def run_argv(python: Path, case: str, episodes: int | None, out: Path) -> list[str]:
    """The ``saht run`` command line of ``case`` under ``python``'s virtualenv."""
    options, default_episodes = CASES[case]
    return [
        str(python.parent / "saht"),
        "run",
        *options.split(),
        "--episodes",
        str(episodes or default_episodes),
        "--out",
        str(out),
        "--no-progress",
    ]


def identical(a: Path, b: Path) -> bool:
    """Whether two run directories hold byte-identical result files (``episodes.csv``: on the
    columns both have, since runs of newer versions also record goals and outcomes)."""
    names = [n for n in RESULT_FILES if (a / n).exists() or (b / n).exists()]
    if not all((a / n).exists() and (b / n).exists() for n in names):
        return False
    return all(
        _same_columns(a / n, b / n) if n == "episodes.csv" else filecmp.cmp(a / n, b / n, False)
        for n in names
    )


def _same_columns(a: Path, b: Path) -> bool:
    """Two CSV files equal on the leading columns they share (one header a prefix of the other)."""
    with open(a, newline="") as fa, open(b, newline="") as fb:
        rows_a, rows_b = list(csv.reader(fa)), list(csv.reader(fb))
    width = min(len(rows_a[0]), len(rows_b[0])) if rows_a and rows_b else 0
    if len(rows_a) != len(rows_b):
        return False
    return all(x[:width] == y[:width] for x, y in zip(rows_a, rows_b, strict=True))


def measure_case(case: str, pythons: dict[str, Path], episodes: int | None, repeats: int) -> dict:
    """Interleaved runs of one case under each interpreter, each into its own run directory.

    Returns:
        ``{"results": label -> [Measured], "outs": label -> [run directory]}``.
    """
    scratch = scratch_dir()
    results: dict[str, list] = {label: [] for label in pythons}
    outs: dict[str, list[Path]] = {label: [] for label in pythons}
    for i in range(repeats):
        for label, python in pythons.items():
            out = scratch / f"{case}-{label}-{i}"
            measured = child_usage(run_argv(python, case, episodes, out))
            results[label].append(measured)
            outs[label].append(out)
            print(
                f"  {case} [{i + 1}/{repeats}] {label}: {measured.cpu:.2f} CPU-s, "
                f"{measured.maxrss_mib:.0f} MiB",
                file=sys.stderr,
                flush=True,
            )
    return {"results": results, "outs": outs}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", default=",".join(TARGETS), help=", ".join(CASES))
    parser.add_argument("--episodes", type=int, help="override every case's episodes")
    add_baseline_arguments(parser)
    args = parser.parse_args()
    pythons = {"current": Path(sys.executable)}
    if args.baseline:
        pythons = {
            "baseline": baseline_python(args.baseline, args.baseline_dir, args.baseline_venv),
            **pythons,
        }
    print(
        "| case | episodes | " + " | ".join(f"{k} CPU-s | {k} MiB" for k in pythons) + " | ratio CPU | "
        "target | ratio MiB | repeatable | as baseline |"
    )
    print("|---|---:|" + "---:|---:|" * len(pythons) + "---:|---:|---:|---|---|")
    for case in args.cases.split(","):
        done = measure_case(case, pythons, args.episodes, args.repeats)
        res, outs = done["results"], done["outs"]
        cells = " | ".join(
            f"{statistics.median(m.cpu for m in res[k]):.2f} | {max(m.maxrss_mib for m in res[k]):.0f}"
            for k in pythons
        )
        if args.baseline:
            cpu = ratio_summary([m.cpu for m in res["current"]], [m.cpu for m in res["baseline"]])
            mem = ratio_summary(
                [m.maxrss_mib for m in res["current"]], [m.maxrss_mib for m in res["baseline"]]
            )
            pairs = zip(outs["baseline"], outs["current"], strict=True)
            same = "yes" if all(identical(a, b) for a, b in pairs) else "no"
        else:
            cpu = mem = same = "-"
        runs = outs["current"]
        repeatable = "-" if len(runs) < 2 else "yes" if all(identical(runs[0], b) for b in runs[1:]) else "NO"
        episodes = args.episodes or CASES[case][1]
        target = f"≤ {TARGETS[case]}" if case in TARGETS else "-"
        row = f"| {case} | {episodes:,} | {cells} | {cpu} | {target} | {mem} | {repeatable} | {same} |"
        print(row, flush=True)


if __name__ == "__main__":
    main()

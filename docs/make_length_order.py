"""In how many seeds the policies chosen for the test goals grow with the task (the paper's Fig. 7).

"Fig 7 shows SGIM-PB could adapt the complexity of its policies to the task at hand." The report's
``chosen_lengths.csv`` holds, per run and test set, the mean length of the best policies chosen for
the test goals at the end. This script counts, per learner (group of the report), the seeds in
which those means follow an order of test sets, written with ``<`` between levels and ``,`` within
one: ``touch<object1,object2<sound2`` asks that every mean of a level be below every mean of the
next::

    saht report sweeps/yumi-gamma
    python docs/make_length_order.py sweeps/yumi-gamma/report --order "touch<object1,object2<sound2"
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd


def parse_order(text: str) -> list[list[str]]:
    """``a<b,c<d`` → ``[["a"], ["b", "c"], ["d"]]``; at least two levels, none empty."""
    levels = [[name.strip() for name in level.split(",") if name.strip()] for level in text.split("<")]
    if len(levels) < 2 or any(not level for level in levels):
        raise SystemExit(f"--order {text!r}: give at least two levels of test sets, like a<b,c<d")
    return levels


def in_order(lengths: pd.Series, levels: list[list[str]]) -> bool:
    """Whether one run's mean lengths (indexed by test set) rise strictly from level to level."""
    return all(
        lengths[low].max() < lengths[high].min() for low, high in zip(levels, levels[1:], strict=False)
    )


def order_table(report_dir: Path, order: str) -> str:
    """One Markdown row per group: the seeds whose chosen lengths follow ``order``."""
    levels = parse_order(order)
    table = pd.read_csv(report_dir / "chosen_lengths.csv")
    wanted = {name for level in levels for name in level}
    missing = wanted - set(table["test_set"])
    if missing:
        raise SystemExit(f"{report_dir}: no test set {sorted(missing)} in chosen_lengths.csv")
    lines = ["| learner | order | seeds in that order |", "|---|---|---|"]
    for group, rows in table.groupby("group", sort=False):
        per_seed = rows.pivot(index="seed", columns="test_set", values="mean_length")
        ordered = sum(in_order(per_seed.loc[seed], levels) for seed in per_seed.index)
        lines.append(f"| {group} | {order} | {ordered} of {len(per_seed)} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("report_dir", type=Path, help="a report directory (SWEEP_DIR/report)")
    parser.add_argument("--order", required=True, help='test sets from shortest to longest, e.g. "a<b,c<d"')
    args = parser.parse_args(argv)
    print(order_table(args.report_dir, args.order))


if __name__ == "__main__":
    main()

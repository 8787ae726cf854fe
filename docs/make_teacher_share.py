"""Per seed, the share of SGIM-PB's episodes given to a teacher for each goal subspace.

"The Yumi experiment showed SGIM-PB could adapt the strategy to each outcome subspace." A run's
``episodes.csv`` names each episode's goal subspace and strategy; a teacher episode is one whose
strategy ends in ``-teacher`` (``policy-teacher``, ``procedural-teacher``). This script prints,
per run, the teacher share of each subspace's episodes and the ratio of the largest share to the
smallest, then counts the runs in which that ratio reaches ``--ratio`` (the declared criterion of
claim 3: 2, in at least 9 of 10 seeds)::

    python docs/make_teacher_share.py sweeps/yumi-table-fair/runs/*sgim-pb*
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pandas as pd

TEACHER = "-teacher"


def teacher_shares(run: Path) -> pd.Series:
    """The share of teacher episodes per goal subspace of one run (index: subspace, in order of
    first appearance)."""
    path = run / "episodes.csv"
    if not path.is_file():
        raise SystemExit(f"{run}: no episodes.csv (not a finished run)")
    episodes = pd.read_csv(path, usecols=["goal_subspace", "strategy"])
    taught = episodes["strategy"].str.endswith(TEACHER)
    return taught.groupby(episodes["goal_subspace"], sort=False).mean()


def share_table(runs: list[Path], ratio: float) -> str:
    """One Markdown row per run (learner, seed, shares, largest ÷ smallest), then the count."""
    rows = []
    for run in runs:
        shares = teacher_shares(run)
        config = json.loads((run / "config.json").read_text())["run"]
        rows.append((config["learner"], config["seed"], shares))
    rows.sort(key=lambda r: (r[0], r[1]))
    subspaces = list(dict.fromkeys(name for _, _, shares in rows for name in shares.index))
    lines = [
        f"| learner | seed | {' | '.join(subspaces)} | largest ÷ smallest |",
        f"|---|---:|{'---:|' * len(subspaces)}---:|",
    ]
    met = 0
    for learner, seed, shares in rows:
        smallest = shares.min()
        spread = shares.max() / smallest if smallest > 0 else float("inf")
        met += spread >= ratio
        cells = " | ".join(f"{shares[s]:.3f}" if s in shares.index else "–" for s in subspaces)
        lines.append(f"| {learner} | {seed} | {cells} | {spread:.2f} |")
    lines.append(
        f"\nRuns whose largest share is at least {ratio:g} times the smallest: {met} of {len(rows)}."
    )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path, help="run directories (RUN/episodes.csv)")
    parser.add_argument("--ratio", type=float, default=2.0, help="the criterion's largest ÷ smallest share")
    args = parser.parse_args(argv)
    if args.ratio <= 0:
        raise SystemExit(f"--ratio {args.ratio}: give a positive ratio")
    print(share_table(args.runs, args.ratio))


if __name__ == "__main__":
    main()

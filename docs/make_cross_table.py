"""The common experiment's cross table: every setup × every learner, final error and mean error
over the run per test set, from the report of a sweep directory holding all their runs.

    saht report SWEEP_DIR
    python docs/make_cross_table.py SWEEP_DIR/report > table.md

Each cell is ``final / mean over the run`` (mean over seeds; n seeds in the learner column).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

ORDER = ["random", "random-goal", "sagg-riac", "sgim-acts", "im-pb", "sgim-pb", "chime", "saht"]


def cross_table(report_dir: Path) -> str:
    """The Markdown tables, one per environment."""
    final = pd.read_csv(report_dir / "final_errors.csv")
    means = pd.read_csv(report_dir / "run_means.csv")
    lines = []
    for env, rows in final.groupby("env", sort=False):
        subspaces = list(dict.fromkeys(rows["subspace"]))
        lines += [
            f"#### {env}",
            "",
            "| learner | " + " | ".join(subspaces) + " |",
            "|---|" + "---:|" * len(subspaces),
        ]
        env_means = means[means["env"] == env]
        for learner in sorted(set(rows["learner"]), key=lambda n: ORDER.index(n) if n in ORDER else 99):
            mine = rows[rows["learner"] == learner]
            run_mean = env_means[env_means["learner"] == learner]
            cells = []
            for sub in subspaces:
                f = mine.loc[mine["subspace"] == sub, "mean_error"].mean()
                m = run_mean.loc[run_mean["subspace"] == sub, "mean_error"].mean()
                cells.append(f"{f:.4f} / {m:.4f}")
            lines.append(f"| {learner} (n={mine['seed'].nunique()}) | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def main() -> None:
    """Print the cross table of a report directory."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("report_dir", type=Path)
    print(cross_table(parser.parse_args().report_dir))


if __name__ == "__main__":
    main()

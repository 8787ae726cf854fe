"""The arm-tools tables of docs/results.md: exploration coverage per object space and final error
per test set, for every learner of one or more sweeps, and the IMGEP ordering tested as declared
hypotheses.

Coverage of a space: the share of the 20 × 20 cells of [-1.5, 1.5]² (cells 0.15 wide) reached by
the object's position at the end of a movement (the last sampled point of its outcome) over every
learning episode of a run. The hypotheses (declared before the runs, one family, Holm within it):
``amb`` covers more than ``rmb``, and ``rmb`` more than ``frgb``, on the tool-dependent spaces
``object1`` and ``object2`` (four one-sided exact Mann-Whitney tests over seeds).

    python docs/make_arm_tools_table.py SWEEP_DIR [SWEEP_DIR ...]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.stats import mannwhitneyu

from saht.studies.exploration_plots import read_coverage

CELLS = 20
BOUND = 1.5
SPACES = ("stick1", "stick2", "object1", "object2")
TEST_SETS = ("hand", "stick1", "stick2", "object1", "object2")
ORDER = ("amb", "rmb", "frgb", "sgs", "fc", "random", "sagg-riac", "im-pb", "sgim-pb", "chime", "saht")
HYPOTHESES = [
    ("amb", "rmb", "object1"),
    ("amb", "rmb", "object2"),
    ("rmb", "frgb", "object1"),
    ("rmb", "frgb", "object2"),
]


def coverage(points: np.ndarray) -> float:
    """Share of the grid's cells reached by the final points ``(n, 2)``."""
    if len(points) == 0:
        return 0.0
    cells = np.clip(np.floor((points + BOUND) / (2 * BOUND) * CELLS), 0, CELLS - 1).astype(int)
    return len({(int(a), int(b)) for a, b in cells}) / CELLS**2


def run_rows(sweeps: list[Path]) -> pd.DataFrame:
    """One row per finished run: learner, seed, coverage per space, final error per test set."""
    rows = []
    for sweep in sweeps:
        for run in sorted((sweep / "runs").iterdir()):
            if not (run / "summary.json").is_file():
                continue
            summary = pd.read_json(run / "summary.json", typ="series")
            reached = read_coverage(run)
            row = {"learner": summary["learner"], "seed": int(summary["seed"])}
            for space in SPACES:
                row[f"cov_{space}"] = coverage(reached[space][1][:, -2:])
            for test_set in TEST_SETS:
                row[f"err_{test_set}"] = float(summary["final_error"][test_set])
            rows.append(row)
    return pd.DataFrame(rows)


def holm(pvalues: list[float]) -> list[float]:
    """Holm-adjusted p-values, in the given order."""
    order = np.argsort(pvalues)
    adjusted = np.empty(len(pvalues))
    running = 0.0
    for rank, index in enumerate(order):
        running = max(running, (len(pvalues) - rank) * pvalues[index])
        adjusted[index] = min(1.0, running)
    return adjusted.tolist()


def tables(frame: pd.DataFrame) -> str:
    """The Markdown tables and the hypotheses' verdicts."""
    learners = [name for name in ORDER if name in set(frame["learner"])]
    lines = [
        "| learner | seeds | "
        + " | ".join(f"coverage {s} (%)" for s in SPACES)
        + " | "
        + " | ".join(f"error {t}" for t in TEST_SETS)
        + " |",
        "|---|---|" + "---|" * (len(SPACES) + len(TEST_SETS)),
    ]
    for name in learners:
        group = frame[frame["learner"] == name]
        cells = [
            f"{100 * group[f'cov_{s}'].mean():.1f} ± {100 * group[f'cov_{s}'].std(ddof=1):.1f}"
            for s in SPACES
        ]
        errors = [f"{group[f'err_{t}'].mean():.4f}" for t in TEST_SETS]
        lines.append(f"| `{name}` | {len(group)} | " + " | ".join(cells + errors) + " |")
    lines += [
        "",
        "| hypothesis | space | means (%) | exact Mann-Whitney p | Holm p | verdict |",
        "|---|---|---|---|---|---|",
    ]
    raw, rows = [], []
    for better, worse, space in HYPOTHESES:
        a = frame[frame["learner"] == better][f"cov_{space}"].to_numpy()
        b = frame[frame["learner"] == worse][f"cov_{space}"].to_numpy()
        p = float(mannwhitneyu(a, b, alternative="greater", method="exact").pvalue)
        raw.append(p)
        rows.append((better, worse, space, a.mean(), b.mean()))
    for (better, worse, space, ma, mb), p, ph in zip(rows, raw, holm(raw), strict=True):
        verdict = "holds" if ph < 0.05 else "not shown"
        means = f"{100 * ma:.1f} vs {100 * mb:.1f}"
        lines.append(f"| `{better}` > `{worse}` | {space} | {means} | {p:.4f} | {ph:.4f} | {verdict} |")
    lines += ["", *exploratory_errors(frame)]
    return "\n".join(lines)


def exploratory_errors(frame: pd.DataFrame) -> list[str]:
    """The same pairs on final error (lower is better): exploratory, not declared, no correction."""
    lines = [
        "| exploratory (not declared) | test set | mean errors | exact Mann-Whitney p (one-sided) |",
        "|---|---|---|---|",
    ]
    for better, worse, space in HYPOTHESES:
        a = frame[frame["learner"] == better][f"err_{space}"].to_numpy()
        b = frame[frame["learner"] == worse][f"err_{space}"].to_numpy()
        p = float(mannwhitneyu(a, b, alternative="less", method="exact").pvalue)
        lines.append(f"| `{better}` < `{worse}` | {space} | {a.mean():.4f} vs {b.mean():.4f} | {p:.4f} |")
    return lines


def main(argv: list[str]) -> int:
    if not argv:
        print(__doc__.strip().splitlines()[-1].strip(), file=sys.stderr)
        return 2
    missing = [a for a in argv if not (Path(a) / "runs").is_dir()]
    if missing:
        print(f"not a sweep directory (no runs/): {missing[0]}; run its saht sweep first", file=sys.stderr)
        return 2
    print(tables(run_rows([Path(a) for a in argv])))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))

"""The playground's start-regime comparison: every learner's final error per test set, one block
of rows per start regime, with and without context, from the reports of several sweeps.

    saht report sweeps/playground-fair-reset10 ...      # and the other sweeps
    python docs/make_regime_table.py \\
        "reset every 10=sweeps/playground-fair-reset10/report" \\
        "reset every 10=sweeps/playground-blind-reset10/report" ...

Each argument is ``REGIME=REPORT_DIR``; reports of one regime are listed together. A row is one
group of a report (a learner, with the context it recalled with: ``context`` resolved in its run's
``config.json``, ``none`` when the learner does not recall policies or runs without). A cell is
the mean final error over seeds with its Student-t 95 % interval as the report's
``group_statistics.csv`` gives them, ``mean [low, high]``, three significant digits; ``constant``
when every seed gave the same value. The first column also
gives the number of seeds.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pandas as pd

ORDER = ["random", "random-goal", "sagg-riac", "sgim-acts", "im-pb", "sgim-pb", "chime", "saht"]


def _sig(x: float) -> str:
    return f"{x:.3g}"


def cell(row) -> str:
    """``mean [low, high]`` from a row of the report's ``group_statistics.csv`` (its Student-t
    interval; ``mean, constant`` or ``mean, one seed`` where the report gives none)."""
    mean, kind = row["mean"], row["interval"]
    if kind == "constant":
        return f"{_sig(mean)}, constant"
    if kind == "single seed":
        return f"{_sig(mean)}, one seed"
    return f"{_sig(mean)} [{_sig(row['ci_low'])}, {_sig(row['ci_high'])}]"


def contexts(report_dir: Path) -> dict[str, str]:
    """Each group's context (from a run of it: ``SWEEP/runs/RUN/config.json``)."""
    final = pd.read_csv(report_dir / "final_errors.csv")
    found = {}
    for (learner, group, seed), _ in final.groupby(["learner", "group", "seed"], sort=False):
        if group in found:
            continue
        runs = sorted((report_dir.parent / "runs").glob(f"*__{learner}__{seed}__*/config.json"))
        runs = runs or sorted((report_dir.parent / "runs").glob(f"*__{learner}__{seed}/config.json"))
        params = json.loads(runs[0].read_text())["resolved"]["learner"]["params"] if runs else {}
        found[group] = str(params.get("context", "none"))
    return found


def regime_rows(regime: str, report_dirs: list[Path], subspaces: list[str]) -> list[str]:
    """The table rows of one regime: every group of its reports, in the learners' order."""
    rows = []
    for report_dir in report_dirs:
        stats = pd.read_csv(report_dir / "group_statistics.csv")
        stats = stats[stats["measure"] == "final_error"].set_index(["group", "subspace"])
        context = contexts(report_dir)
        for (learner, group), n in stats.groupby(["learner", "group"], sort=False)["n"].max().items():
            cells = [cell(stats.loc[(group, s)]) for s in subspaces]
            key = (ORDER.index(learner) if learner in ORDER else 99, context[group] != "none")
            head = f"| {regime} | {group} (n={n}) | {context[group]} | "
            rows.append((key, head + " | ".join(cells) + " |"))
    return [line for _, line in sorted(rows, key=lambda r: r[0])]


def regime_table(pairs: list[tuple[str, Path]]) -> str:
    """The Markdown table over every ``(regime, report_dir)``."""
    by_regime: dict[str, list[Path]] = {}
    for regime, report_dir in pairs:
        by_regime.setdefault(regime, []).append(report_dir)
    first = pd.read_csv(pairs[0][1] / "final_errors.csv")
    subspaces = list(dict.fromkeys(first["subspace"]))
    lines = [
        "| regime | learner | context | " + " | ".join(subspaces) + " |",
        "|---|---|---|" + "---:|" * len(subspaces),
    ]
    for regime, dirs in by_regime.items():
        lines += regime_rows(regime, dirs, subspaces)
    return "\n".join(lines)


def _pair(text: str) -> tuple[str, Path]:
    regime, sep, path = text.partition("=")
    if not sep or not regime or not path:
        raise argparse.ArgumentTypeError(f"{text!r}: give REGIME=REPORT_DIR")
    report_dir = Path(path)
    for name in ("final_errors.csv", "group_statistics.csv"):
        if not (report_dir / name).is_file():
            raise argparse.ArgumentTypeError(f"{report_dir}: no {name} (run saht report first)")
    return regime, report_dir


def main(argv: list[str] | None = None) -> None:
    """Print the regime table of the reports given."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("pairs", nargs="+", type=_pair, metavar="REGIME=REPORT_DIR")
    print(regime_table(parser.parse_args(argv).pairs))


if __name__ == "__main__":
    main()

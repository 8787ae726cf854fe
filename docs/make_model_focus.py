"""Whether CHIME focuses on newly created models (the paper's Fig. 4 claim), from finished runs.

"CHIME manages well the time spent on each model and focuses on newly created and interesting
models instead of already known ones." For every model of H but the first (the first has no
older rival), this compares the share of episodes that chose it in the ``--window`` episodes
after its creation with its share over the rest of the run. A learner that focuses on new
models chooses a model more often while it is new. Per run: the models, how many were chosen
more while new, and the median of both shares; then one line over all runs with a Wilcoxon
signed-rank test of the paired shares (one pair per model)::

    python docs/make_model_focus.py sweeps/priors/runs/playground__chime__? --window 1000

A model created less than ``2 × window`` episodes before the end is left out (no "later" to
compare with). Each run's final state is loaded with ``saht.load``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from scipy import stats

import saht

COLUMNS = ("run", "models compared", "chosen more while new", "median share new", "median share later")


def shares(choice: np.ndarray, created: list[int], window: int) -> list[tuple[float, float]]:
    """(share while new, share later) of every model but the first, from the model chosen in each
    episode (``choice``: its index in H's records, -1 for none) and each model's creation episode."""
    pairs = []
    for index, start in enumerate(created):
        if index == 0 or start + 2 * window > len(choice):
            continue
        new = choice[start : start + window]
        later = choice[start + window :]
        pairs.append((float(np.mean(new == index)), float(np.mean(later == index))))
    return pairs


def model_shares(run_dir: Path, window: int) -> list[tuple[float, float]]:
    """:func:`shares` of a finished CHIME or ``saht`` run, from its final state."""
    learner = saht.load(run_dir).learner
    created = [record.created_episode for record in learner.hierarchy.records]
    return shares(np.asarray(learner.model_choice.data), created, window)


def focus_table(run_dirs: list[Path], window: int) -> str:
    """The Markdown table: one row per run and one over all runs."""
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    everything: list[tuple[float, float]] = []
    for run_dir in run_dirs:
        pairs = model_shares(run_dir, window)
        everything += pairs
        lines.append(_row(run_dir.name, pairs))
    total = _row(f"all {len(run_dirs)} runs", everything)
    if len(everything) >= 2:
        new, later = np.array(everything).T
        p = stats.wilcoxon(new, later, alternative="greater").pvalue if np.any(new != later) else 1.0
        n = len(everything)
        total += f"\n\nWilcoxon signed-rank, share while new > share later, over {n} models: p = {p:.3g}"
    return "\n".join([*lines, total])


def _row(name: str, pairs: list[tuple[float, float]]) -> str:
    if not pairs:
        return f"| {name} | 0 | – | – | – |"
    new, later = np.array(pairs).T
    more = int(np.sum(new > later))
    return f"| {name} | {len(pairs)} | {more} | {np.median(new):.3f} | {np.median(later):.3f} |"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path, help="finished CHIME or saht run directories")
    parser.add_argument("--window", type=int, default=1000, help="episodes a model counts as new (1000)")
    args = parser.parse_args(argv)
    print(focus_table(args.runs, args.window))


if __name__ == "__main__":
    main()

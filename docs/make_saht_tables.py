"""The tables of docs/saht.md that ``saht report`` does not make, from finished run directories:

- primitives executed per test goal at the end of each run (its final evaluation replayed with
  ``saht.load``: the same attempts, goal by goal), over all goals and over the goals reached
  (normalised error at most ``--reached``);
- how often each run called the planner (the ``planning`` strategy), in the first and the last
  fifth of its episodes, overall and per goal subspace; per subspace also from the first planned
  episode on (planning cannot start before a model of H controls the subspace).

    python docs/make_saht_tables.py sweeps/s4/playground/runs/* sweeps/cross-playground/runs/*
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path

import numpy as np
import pandas as pd

import saht

PLANNING = "planning"


def primitives_per_goal(run_dir: Path, reached: float) -> dict[str, tuple[float, float, int]]:
    """Per test set: (mean primitives over all goals, over the goals reached, goals reached)."""
    loaded = saht.load(run_dir)
    out = {}
    for name, rows in loaded.goal_errors().items():
        ok = rows[:, 0] <= reached
        out[name] = (
            float(rows[:, 2].mean()),
            float(rows[ok, 2].mean()) if ok.any() else np.nan,
            int(ok.sum()),
        )
    return out


def _fifths(flags: np.ndarray) -> tuple[float, float]:
    n = len(flags)
    fifth = max(1, n // 5)
    return float(flags[:fifth].mean()) if n else np.nan, float(flags[-fifth:].mean()) if n else np.nan


def planner_shares(run_dir: Path) -> dict[str, tuple[float, float, float, float]]:
    """Per goal subspace (and ``(all)``): planner share in the first and last fifth of the run's
    episodes with goals there, and in the first and last fifth of those from the first planned
    one on."""
    episodes = pd.read_csv(run_dir / "episodes.csv", usecols=["goal_subspace", "strategy"])
    episodes["goal_subspace"] = episodes["goal_subspace"].fillna("(none)")
    shares = {}
    groups = [("(all)", episodes), *episodes.groupby("goal_subspace", sort=True)]
    for name, rows in groups:
        flags = (rows["strategy"] == PLANNING).to_numpy(dtype=float)
        planned = np.flatnonzero(flags)
        since = flags[planned[0] :] if len(planned) else np.empty(0)
        shares[name] = (*_fifths(flags), *_fifths(since))
    return shares


def _learner(run_dir: Path) -> str:
    return json.loads((run_dir / "config.json").read_text())["run"]["learner"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--reached", type=float, default=0.05, help="a goal is reached at this error or less")
    args = parser.parse_args()
    per_learner: dict[str, list] = defaultdict(list)
    shares: dict[str, list] = defaultdict(list)
    for run in sorted(args.runs):
        learner = _learner(run)
        per_learner[learner].append(primitives_per_goal(run, args.reached))
        if learner == "saht":
            shares[run.name] = planner_shares(run)
    print(f"Primitives per test goal at the end (mean over seeds; reached: error ≤ {args.reached})\n")
    print("| learner | test set | all goals | goals reached | reached per seed |")
    print("|---|---|---:|---:|---:|")
    for learner, runs in per_learner.items():
        for name in runs[0]:
            rows = np.array([r[name] for r in runs])
            reached = rows[~np.isnan(rows[:, 1]), 1]
            cell = f"{reached.mean():.2f}" if len(reached) else "–"
            label = f"{learner} (n={len(runs)})"
            print(f"| {label} | {name} | {rows[:, 0].mean():.2f} | {cell} | {rows[:, 2].mean():.1f} |")
    print("\nPlanner share, first fifth → last fifth (of the episodes with goals there; then from the")
    print("first planned episode on)\n")
    subspaces = sorted({s for run in shares.values() for s in run})
    print("| run | " + " | ".join(subspaces) + " |")
    print("|---|" + "---:|" * len(subspaces))
    for run, values in shares.items():
        cells = []
        for s in subspaces:
            a, b, c, d = values.get(s, (np.nan,) * 4)
            cells.append(f"{a:.3f}→{b:.3f} ({c:.3f}→{d:.3f})")
        print(f"| {run} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()

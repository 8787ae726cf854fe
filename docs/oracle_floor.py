"""Print the oracle floor of the built-in test sets: the world's own solver within K primitives.

    python docs/oracle_floor.py playground 1 12 60
    python docs/oracle_floor.py playground 12 60 push_goals=true start_regime=random
    python docs/oracle_floor.py yumi-table 4 8

Arguments after the environment: budgets K, and environment parameters ``KEY=VALUE`` (the value
read as JSON when it parses, else as text).

One Markdown row per K: per test set, the oracle's mean error and the share of goals it reaches
within 0.01 (normalised), each goal from the evaluation's start (``saht.learners.oracle``).
"""

from __future__ import annotations

import json
import sys

import saht
from saht.learners.oracle import oracle_floor


def main(argv: list[str]) -> None:
    """Print the table for the environment and budgets of ``argv``."""
    if len(argv) < 2:
        sys.exit("usage: python docs/oracle_floor.py ENV K [K ...] [KEY=VALUE ...]")
    name = argv[0]
    params = dict(_param(a) for a in argv[1:] if "=" in a)
    budgets = [int(k) for k in argv[1:] if "=" not in k]
    rows = {k: oracle_floor(saht.make(name, **params), k) for k in budgets}
    sets = list(rows[budgets[0]])
    print("| K | " + " | ".join(sets) + " |")
    print("|---:|" + "---|" * len(sets))
    for k, floor in rows.items():
        cells = [f"{floor[s]['error']:.3g} ({floor[s]['reached']:.0%})" for s in sets]
        print(f"| {k} | " + " | ".join(cells) + " |")


def _param(text: str) -> tuple[str, object]:
    key, _, value = text.partition("=")
    try:
        return key, json.loads(value)
    except ValueError:
        return key, value


if __name__ == "__main__":
    main(sys.argv[1:])

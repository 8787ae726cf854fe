"""saht against Explauto 1.4 on the 50-joint arm: whole-process CPU time, side by side.

Explauto's SAGG-RIAC-like ``tree`` learner (``explauto_arm.py``, run by an interpreter that has
Explauto installed) and ``saht run --learner sagg-riac`` on the same task: the ``high_dimensional``
simple arm (50 joints, 2-D hand position), the same number of episodes, an evaluation every 500
episodes on 100 reachable hand positions. Runs alternate (Explauto, saht, Explauto, ...) and each
is timed from outside (its own ``rusage``); the table gives Explauto / saht, the median of the pairs'
ratios and their range.

Explauto 1.4 installs on Python 3.11 only with old tools (no wheel; its setup uses ``use_2to3``)::

    python3.11 -m venv explauto-venv
    explauto-venv/bin/pip install "setuptools<58" wheel "numpy>=1.23,<1.24" "scipy<1.12" \
        "scikit-learn<1.3" "matplotlib<3.8"
    explauto-venv/bin/pip install --no-build-isolation --no-deps explauto==1.4.0

    python benchmarks/bench_explauto.py --explauto-python explauto-venv/bin/python [--episodes 40000]
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

from baseline import child_usage, scratch_dir

HERE = Path(__file__).resolve().parent
EVAL_EVERY, TEST_GOALS = 500, 100


def explauto_argv(python: Path, episodes: int, seed: int) -> list[str]:
    """Explauto's ``tree`` goal babbling for ``episodes`` episodes under ``python``."""
    return [
        str(python),
        str(HERE / "explauto_arm.py"),
        *("--episodes", str(episodes), "--eval-every", str(EVAL_EVERY)),
        *("--test-goals", str(TEST_GOALS), "--seed", str(seed)),
    ]


def saht_argv(learner: str, episodes: int, seed: int, out: Path) -> list[str]:
    """``saht run`` of ``learner`` on the same arm, from this checkout's virtualenv."""
    return [
        str(Path(sys.executable).parent / "saht"),
        "run",
        *("--env", "simple-arm", "--env-config", "high_dimensional", "--learner", learner),
        *("--episodes", str(episodes), "--eval-every", str(EVAL_EVERY), "--seed", str(seed)),
        *("--out", str(out), "--no-progress"),
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--explauto-python", type=Path, required=True, help="interpreter with Explauto 1.4")
    parser.add_argument("--episodes", type=int, default=40000)
    parser.add_argument("--learner", default="sagg-riac", help="the saht learner (default sagg-riac)")
    parser.add_argument("--repeats", type=int, default=2, help="interleaved pairs of runs (default 2)")
    args = parser.parse_args()
    scratch, explauto, saht = scratch_dir(), [], []
    for i in range(args.repeats):
        explauto.append(child_usage(explauto_argv(args.explauto_python, args.episodes, i)).cpu)
        saht.append(child_usage(saht_argv(args.learner, args.episodes, i, scratch / f"run-{i}")).cpu)
        progress = f"Explauto {explauto[-1]:.1f} CPU-s, saht {saht[-1]:.1f}"
        print(f"  [{i + 1}/{args.repeats}] {progress}", file=sys.stderr)
    ratios = [e / s for e, s in zip(explauto, saht, strict=True)]
    print("| episodes | Explauto tree CPU-s | saht " + args.learner + " CPU-s | Explauto / saht |")
    print("|---:|---:|---:|---:|")
    print(
        f"| {args.episodes:,} | {statistics.median(explauto):.1f} | {statistics.median(saht):.2f} | "
        f"{statistics.median(ratios):.1f} ({min(ratios):.1f}-{max(ratios):.1f}) |"
    )


if __name__ == "__main__":
    main()

"""CPU time of ``chime`` on ``playground`` (issue 4: 25,000 episodes in ≤ 5 minutes on one core).

Learning only (evaluation is a callback whose cost depends on how often it runs). Prints the CPU
seconds of every block of episodes, the total, the models created and the primitives executed.

    python benchmarks/bench_chime.py [--episodes 25000] [--block 2500] [--seed 0]
"""

from __future__ import annotations

import argparse
import os
import time

for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")  # one core: no BLAS threads

import saht  # noqa: E402 - after the thread settings
from saht.learners import make_learner  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=25000)
    parser.add_argument("--block", type=int, default=2500)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    learner = make_learner("chime", saht.make("playground"), seed=args.seed)
    print("| episodes | block CPU s | total CPU s | primitives | models in H |")
    print("|---:|---:|---:|---:|---|")
    total = 0.0
    for stop in range(args.block, args.episodes + 1, args.block):
        start = time.process_time()
        learner.learn(stop)
        block = time.process_time() - start
        total += block
        models = ", ".join(r.spec.label for r in learner.hierarchy.active)
        print(
            f"| {stop:,} | {block:.1f} | {total:.1f} | {len(learner.transitions):,} | {models} |", flush=True
        )
    verdict = "within" if total <= 300 else "over"
    print(f"{args.episodes:,} episodes: {total:.1f} CPU s ({verdict} the 300 s budget)")
    print(learner.models_summary())


if __name__ == "__main__":
    main()

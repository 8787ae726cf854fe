"""Episodes per CPU-second vs stored episodes, 50-joint simple arm (issue 2's benchmark).

For each learner the memory is grown to each size and a block of episodes is timed there
(CPU time of this process), so the table shows how per-episode cost changes with memory size.

    python benchmarks/bench_core.py [--sizes 1000,10000,100000,1000000] [--block 2000]
"""

from __future__ import annotations

import argparse
import time

import saht
from saht.learners import make_learner


def measure(name: str, sizes: list[int], block: int, seed: int) -> list[tuple[int, float]]:
    """Episodes per CPU-second in a block of episodes run at each memory size."""
    learner = make_learner(name, saht.make("simple-arm", "high_dimensional"), seed=seed)
    rates = []
    for size in sizes:
        learner.learn(size)
        start = time.process_time()
        learner.learn(size + block)
        rates.append((size, block / (time.process_time() - start)))
    return rates


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="1000,10000,40000,100000,1000000")
    parser.add_argument("--block", type=int, default=2000)
    parser.add_argument("--learners", default="random-goal,sagg-riac")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    names = args.learners.split(",")
    rows = {name: measure(name, sizes, args.block, args.seed) for name in names}
    header = "| stored episodes | " + " | ".join(f"{n} (ep/CPU-s)" for n in names) + " |"
    print(header)
    print("|" + "---:|" * (len(names) + 1))
    for i, size in enumerate(sizes):
        cells = " | ".join(f"{rows[n][i][1]:,.0f}" for n in names)
        print(f"| {size:,} | {cells} |")
    for n in names:
        ratio = rows[n][sizes.index(100000)][1] / rows[n][0][1] if 100000 in sizes else float("nan")
        print(f"{n}: rate at 1e5 / rate at {sizes[0]:,} = {ratio:.2f}")


if __name__ == "__main__":
    main()

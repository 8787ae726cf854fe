"""Benchmark of ``yumi-table``: µs per ``execute`` (one DMP primitive), per episode and per setup.

The budget: a learner runs 25,000 episodes (about 2 primitives each) in ≤ 60 s on one core
including its own overhead, so one ``execute`` should cost well under 0.4 ms.

Episodes here are random complex policies of 1..4 primitives, with ``reset`` and
``begin_episode`` before each (as a learner does); CPU time of this process is measured.

Usage: ``python benchmarks/bench_yumi_table.py [n_episodes] [--dls] [--repeat=N]``; with
``--repeat``, the episodes are timed N times (seeds 0..N-1) and the fastest run is reported, which
steadies the figure on a busy machine.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from saht.envs.yumi import YumiTable


def setup_costs() -> dict[str, float]:
    """Seconds to build the reach map (once per process) and the test goals (once per env)."""
    start = time.process_time()
    env = YumiTable()
    _ = env.reach_map
    built = time.process_time()
    env.test_goals()
    return {"reach map": built - start, "test goals": time.process_time() - built}


def run(n_episodes: int, tracking: str, seed: int = 0) -> dict[str, float]:
    """Time ``n_episodes`` random episodes; return µs per execute and per episode, and stats."""
    env = YumiTable(tracking=tracking)
    rng = np.random.default_rng(seed)
    lengths = rng.integers(1, 5, n_episodes)
    primitives = env.policy_space.sample(rng, int(lengths.sum()))
    env.reset(seed=seed)
    env.execute(primitives[0])  # build the reach map outside the timing
    counts: dict[str, int] = {}
    k = 0
    start = time.process_time()
    for length in lengths:
        env.reset()
        env.begin_episode()
        for _ in range(length):
            outcomes = env.execute(primitives[k])
            k += 1
        for name in outcomes:
            counts[name] = counts.get(name, 0) + 1
    elapsed = time.process_time() - start
    result = {
        "us_per_execute": 1e6 * elapsed / k,
        "us_per_episode": 1e6 * elapsed / n_episodes,
        "primitives": k,
    }
    result.update({f"episodes with {name}": c / n_episodes for name, c in counts.items()})
    return result


def main() -> None:
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    tracking = "dls" if "--dls" in sys.argv else "map"
    repeats = [int(a.split("=", 1)[1]) for a in sys.argv[1:] if a.startswith("--repeat=")]
    n_episodes = int(args[0]) if args else (200 if tracking == "dls" else 25_000)
    for name, seconds in setup_costs().items():
        print(f"setup: {name}: {seconds:.2f} s")
    runs = [run(n_episodes, tracking, seed) for seed in range(repeats[-1] if repeats else 1)]
    result = min(runs, key=lambda r: r["us_per_execute"])
    print(f"tracking={tracking}: {n_episodes} episodes, {result.pop('primitives')} primitives")
    print(f"  {result.pop('us_per_execute'):.1f} µs per execute (CPU time)")
    print(f"  {result.pop('us_per_episode'):.1f} µs per episode incl. reset")
    for name, share in result.items():
        print(f"  {name}: {100 * share:.1f} %")


if __name__ == "__main__":
    main()

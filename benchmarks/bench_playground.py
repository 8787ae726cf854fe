"""Benchmark of ``playground``: µs per ``execute`` (one primitive) and per ``reset``.

CHIME's budget is 25,000 episodes in ≤ 5 min, so one primitive must cost well under 1 ms.

Usage: ``python benchmarks/bench_playground.py [n_primitives]``
"""

from __future__ import annotations

import sys
import time

import numpy as np

from saht.envs.playground import Playground


def bench_execute(env: Playground, n: int, seed: int = 0) -> float:
    """Mean µs per execute of uniform random primitives, resetting every 10 × 4 primitives."""
    primitives = env.policy_space.sample(np.random.default_rng(seed), n)
    env.reset(seed=seed)
    start = time.perf_counter()
    for k, primitive in enumerate(primitives):
        if k % 40 == 0:
            env.reset()
        env.execute(primitive)
    return (time.perf_counter() - start) / n * 1e6


def bench_reset(env: Playground, n: int = 2000) -> float:
    """Mean µs per reset (the world is rebuilt)."""
    start = time.perf_counter()
    for _ in range(n):
        env.reset()
    return (time.perf_counter() - start) / n * 1e6


def main() -> None:
    """Print µs per execute for the default configuration and a few physics step counts."""
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 20_000
    for steps in (10, 20, 40):
        env = Playground(physics_steps=steps)
        bench_execute(env, 500)  # warm-up
        label = " (default)" if steps == Playground().physics_steps else ""
        print(f"physics_steps={steps:3d}{label}: {bench_execute(env, n):7.1f} µs per execute")
    print(f"reset: {bench_reset(Playground()):7.1f} µs")


if __name__ == "__main__":
    main()

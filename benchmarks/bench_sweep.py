"""Wall time of a sweep of equal runs on 1 and on 2 local Dask workers, and their ratio.

Each measurement starts a fresh local cluster (``saht.sweep.local_cluster``), imports saht in its
workers, then times ``run_sweep`` over a new sweep directory (so no run is skipped). ``sweep`` is
that time; ``total`` adds the cluster's start-up. ``--dask-defaults`` also measures a cluster
with Dask's default worker environment (``MALLOC_TRIM_THRESHOLD_=65536``) for comparison.

    python benchmarks/bench_sweep.py [--runs 8] [--env yumi-table] [--learner sagg-riac]
                                     [--episodes 2000] [--repeat 1] [--dask-defaults]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

from distributed import Client, LocalCluster

from saht.sweep import SweepSpec, local_cluster, run_sweep


def _import_saht() -> int:
    import saht.experiment  # noqa: F401 - warm the worker up

    return os.getpid()


def measure(spec: SweepSpec, workers: int, dask_defaults: bool = False) -> tuple[float, float]:
    """(sweep seconds, total seconds including cluster start-up) of one sweep."""
    start = time.perf_counter()
    if dask_defaults:  # Dask's nanny also sets the variable in this process: measure this last
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, dashboard_address=":0")
    else:
        cluster = local_cluster(workers)
    with cluster, Client(cluster) as client, tempfile.TemporaryDirectory() as out:
        client.run(_import_saht)
        sweep_start = time.perf_counter()
        record = run_sweep(spec, out, client=client, progress=False)
        end = time.perf_counter()
    if record["counts"] != {"done": len(record["runs"])}:
        raise RuntimeError(f"runs did not all finish: {record['counts']}")
    return end - sweep_start, end - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=8)
    parser.add_argument("--env", default="yumi-table")
    parser.add_argument("--env-config", default=None)
    parser.add_argument("--learner", default="sagg-riac")
    parser.add_argument("--episodes", type=int, default=2000)
    parser.add_argument("--repeat", type=int, default=1, help="measure each setting this often")
    parser.add_argument("--dask-defaults", action="store_true",
                        help="also measure 2 workers with Dask's MALLOC_TRIM_THRESHOLD_=65536")
    args = parser.parse_args()
    spec = SweepSpec.from_dict({
        "env": args.env, "env_config": args.env_config, "learners": [args.learner],
        "seeds": f"0-{args.runs - 1}", "episodes": args.episodes,
        "eval_every": max(1, args.episodes // 2)}).validate()
    settings = [("1 worker", 1, False), ("2 workers", 2, False)]
    if args.dask_defaults:
        settings.append(("2 workers, Dask default MALLOC_TRIM_THRESHOLD_", 2, True))
    print(f"{args.runs} runs of {args.learner} on {args.env}, {args.episodes} episodes each; "
          f"load average before: {os.getloadavg()[0]:.2f}")
    times = {}
    for label, workers, defaults in settings:
        for attempt in range(args.repeat):
            sweep, total = measure(spec, workers, defaults)
            times.setdefault(label, []).append((sweep, total))
            print(f"{label:48s} sweep {sweep:6.2f} s   total {total:6.2f} s   (#{attempt + 1})")
    one, two = min(times["1 worker"]), min(times["2 workers"])
    print(f"ratio 2 workers / 1 worker (best of {args.repeat}): sweep {two[0] / one[0]:.3f}, "
          f"total {two[1] / one[1]:.3f}")


if __name__ == "__main__":
    main()

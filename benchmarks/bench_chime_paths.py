"""Where a CHIME (or ``saht``) run's CPU time goes: exclusive CPU seconds of its hot paths.

Runs one whole ``saht run`` in this process (the CLI's own code path: evaluation, figures and all)
with a thin CPU-time wrapper around each of the functions below; each row is the function's own
time, the wrapped functions it calls subtracted (compiled kernels and numpy calls that are not
wrapped count for their caller). The wrappers cost about a microsecond a call, so the total is a
little above an unwrapped run's.

    python benchmarks/bench_chime_paths.py [--learner chime] [--episodes 5000] [--out DIR]
"""

from __future__ import annotations

import argparse
import collections
import importlib
import os
import tempfile
import time

for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")  # one core: no BLAS threads

#: (module, class or None, function): the hot paths of a closed-loop episode and of evaluation.
PATHS = (
    ("saht.core.memory_index", "NearestNeighbourIndex", "query_batch"),
    ("saht.learners.models.model", "Model", "inverse"),
    ("saht.learners.models.model", "Model", "_fits_at"),
    ("saht.learners.models.model", "Model", "_neighbour_fits"),
    ("saht.learners.models.model", "Model", "check_move"),
    ("saht.learners.models.model", "Model", "sync"),
    ("saht.learners.models.model", "Model", "errors"),
    ("saht.learners.models.fit_kernels", None, "fit_neighbourhoods"),
    ("saht.learners.models.hierarchy", "ModelHierarchy", "update"),
    ("saht.learners.planning.planner", "Planner", "plan"),
    ("saht.learners.planning.planner", None, "grow_round"),
    ("saht.learners.planning.kernels", None, "free_moves"),
    ("saht.learners.planning.execution", "Executor", "reach"),
    ("saht.learners.planning.execution", "Executor", "_step"),
    ("saht.learners.chime", "ChimeLearner", "_act"),
    ("saht.learners.chime", "ChimeLearner", "_monitor"),
    ("saht.envs.playground.world", "Playground", "execute"),
    ("saht.envs.playground.world", "Playground", "observe"),
    ("saht.learners.base", "Learner", "step"),
    ("saht.learners.evaluation", "Evaluator", "evaluate"),
    ("saht.runs.experiment", None, "_finish"),
)


class PathClock:
    """Exclusive CPU time and calls of wrapped functions (nested wrapped calls subtracted)."""

    def __init__(self) -> None:
        self.seconds: collections.Counter = collections.Counter()
        self.calls: collections.Counter = collections.Counter()
        self._stack: list[float] = []

    def wrap(self, module: str, owner: str | None, name: str) -> None:
        """Replace ``module.owner.name`` (or ``module.name``) by a timed wrapper."""
        where = importlib.import_module(module)
        target = getattr(where, owner) if owner else where
        function, key = getattr(target, name), f"{owner or module.rsplit('.', 1)[-1]}.{name}"
        clock, stack, seconds, calls = time.thread_time, self._stack, self.seconds, self.calls

        def timed(*args, **kwargs):
            start = clock()
            stack.append(0.0)
            try:
                return function(*args, **kwargs)
            finally:
                spent, inner = clock() - start, stack.pop()
                seconds[key] += spent - inner
                calls[key] += 1
                if stack:
                    stack[-1] += spent

        setattr(target, name, timed)

    def table(self, total: float) -> str:
        """The paths by exclusive time, as a markdown table."""
        rows = ["| path | CPU s | share | calls | µs a call |", "|---|---:|---:|---:|---:|"]
        for key, spent in self.seconds.most_common():
            calls = self.calls[key]
            rows.append(
                f"| {key} | {spent:.2f} | {spent / total:.1%} | {calls:,} | {1e6 * spent / calls:.1f} |"
            )
        rows.append(f"| (not in a wrapped path) | {total - sum(self.seconds.values()):.2f} | | | |")
        return "\n".join(rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--learner", default="chime")
    parser.add_argument("--env", default="playground")
    parser.add_argument("--episodes", type=int, default=5000)
    parser.add_argument("--out", default=None, help="run directory (default: a temporary one)")
    args = parser.parse_args()
    paths = PathClock()
    for path in PATHS:
        paths.wrap(*path)
    from saht.cli import main as cli

    with tempfile.TemporaryDirectory() as scratch:
        out = args.out or os.path.join(scratch, "run")
        start = time.thread_time()
        cli(
            ["run", "--env", args.env, "--learner", args.learner, "--episodes", str(args.episodes)]
            + ["--out", out, "--no-progress", "--overwrite"]
        )
        total = time.thread_time() - start
    print(f"{args.learner} on {args.env}, {args.episodes:,} episodes: {total:.2f} CPU s in the run")
    print(paths.table(total))


if __name__ == "__main__":
    main()

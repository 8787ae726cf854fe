"""Side-by-side timing against an earlier commit (the ``--baseline REV`` option of the benchmarks).

A benchmark that takes ``--baseline REV`` builds that commit once, as a git worktree (never
committed to) with its own virtual environment holding a non-editable install of it, and then runs
the same measurement in a subprocess of each interpreter — the baseline's and the one running the
benchmark (this checkout) — interleaved (baseline, current, baseline, current, ...) in one session
on the same machine. Figures are reported as ratios current / baseline, so that a busy machine or
another day changes both sides alike. CPU time and peak resident memory of each subprocess come
from ``os.wait4`` (the child's own ``rusage``), never from wall time.

    from baseline import add_baseline_arguments, baseline_python, side_by_side
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

__all__ = [
    "Measured",
    "add_baseline_arguments",
    "baseline_python",
    "child_usage",
    "ratio_summary",
    "side_by_side",
]

REPO = Path(__file__).resolve().parents[1]
ONE_CORE = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def add_baseline_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--baseline REV``, ``--baseline-dir``, ``--baseline-venv`` and ``--repeats``."""
    parser.add_argument("--baseline", metavar="REV", help="time this commit side by side, print ratios")
    parser.add_argument("--baseline-dir", type=Path, help="its worktree (default ../saht-baseline-REV)")
    parser.add_argument("--baseline-venv", type=Path, help="its virtualenv (default WORKTREE-venv)")
    parser.add_argument("--repeats", type=int, default=3, help="interleaved pairs of runs (default 3)")


def _git(*args: str, cwd: Path = REPO) -> str:
    return subprocess.run(["git", *args], cwd=cwd, check=True, capture_output=True, text=True).stdout.strip()


def baseline_python(rev: str, worktree: Path | None = None, venv: Path | None = None) -> Path:
    """The interpreter of a virtualenv holding commit ``rev`` installed (created on first use).

    The worktree is ``git worktree add --detach`` of ``rev`` (reused when it already holds that
    commit); the virtualenv gets ``pip install`` of the worktree (reused when its marker file
    names the same commit).

    Raises:
        SystemExit: the worktree exists but holds another commit.
    """
    sha = _git("rev-parse", "--verify", f"{rev}^{{commit}}")
    worktree = worktree or REPO.parent / f"saht-baseline-{sha[:12]}"
    venv = venv or worktree.with_name(worktree.name + "-venv")
    if not worktree.exists():
        _git("worktree", "add", "--detach", str(worktree), sha)
    elif _git("rev-parse", "HEAD", cwd=worktree) != sha:
        raise SystemExit(f"{worktree} holds another commit than {rev} ({sha[:12]})")
    python, marker = venv / "bin" / "python", venv / "saht-baseline-rev"
    if not (python.exists() and marker.exists() and marker.read_text().strip() == sha):
        print(f"building baseline {sha[:12]} in {venv} ...", file=sys.stderr, flush=True)
        if not python.exists():
            subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
        subprocess.run([str(python), "-m", "pip", "install", "-q", str(worktree)], check=True)
        marker.write_text(sha + "\n")
    return python


@dataclass
class Measured:
    """One subprocess run: CPU seconds (user + system), peak resident memory, its stdout."""

    cpu: float
    maxrss_mib: float
    stdout: str
    extra: dict = field(default_factory=dict)


def child_usage(argv: list[str], cwd: Path | None = None, env: dict[str, str] | None = None) -> Measured:
    """Run ``argv`` to the end (in ``env``, this process's environment if None); its own CPU
    time (and that of the processes it waited for) and peak RSS from ``os.wait4``.

    A last stdout line that is a JSON object is parsed into :attr:`Measured.extra` (how a
    benchmark's worker reports its in-process figures).

    Raises:
        RuntimeError: the command failed (with its stderr's tail).
    """
    env = {**(os.environ if env is None else env), **ONE_CORE}
    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        proc = subprocess.Popen(argv, cwd=cwd, env=env, stdout=out, stderr=err)
        _, status, usage = os.wait4(proc.pid, 0)
        proc.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        err.seek(0)
        stdout, stderr = out.read(), err.read()
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)} exited {proc.returncode}: {stderr[-2000:]}")
    lines = stdout.strip().splitlines()
    extra = json.loads(lines[-1]) if lines and lines[-1].startswith("{") else {}
    return Measured(usage.ru_utime + usage.ru_stime, usage.ru_maxrss / 1024, stdout, extra)


def side_by_side(commands: dict[str, list[str]], repeats: int, cwd: Path | None = None) -> dict:
    """Run each labelled command ``repeats`` times, interleaved in the order given.

    Returns:
        label -> list of :class:`Measured`, in run order.
    """
    results: dict[str, list[Measured]] = {label: [] for label in commands}
    for i in range(repeats):
        for label, argv in commands.items():
            measured = child_usage(argv, cwd)
            results[label].append(measured)
            print(
                f"  [{i + 1}/{repeats}] {label}: {measured.cpu:.2f} CPU-s, {measured.maxrss_mib:.0f} MiB",
                file=sys.stderr,
                flush=True,
            )
    return results


def ratio_summary(current: list[float], baseline: list[float]) -> str:
    """``median ratio (min-max over pairs)`` of current / baseline, pair by pair."""
    ratios = [c / b for c, b in zip(current, baseline, strict=True)]
    return f"{statistics.median(ratios):.3f} ({min(ratios):.3f}-{max(ratios):.3f})"


def scratch_dir() -> Path:
    """A fresh temporary directory for the subprocesses' run directories."""
    return Path(tempfile.mkdtemp(prefix="saht-bench-"))

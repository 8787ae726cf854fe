"""A process's fixed costs: numba and matplotlib are imported only where they are used (a kernel's
first call, a figure), and ``--no-figures`` skips a run's figures and nothing else."""

from __future__ import annotations

import filecmp
import json
import os
import pickle
import signal
import subprocess
import sys
from pathlib import Path

from saht.cli import main

#: Imports saht and runs the CLI's help in a fresh process; prints what heavy modules it loaded.
LOADED_BY_IMPORT = """
import contextlib, io, json, sys
import saht
loaded = {"import": [m for m in ("numba", "matplotlib") if m in sys.modules]}
from saht.cli import main
with contextlib.redirect_stdout(io.StringIO()):
    try:
        main(["--help"])
    except SystemExit:
        pass
    try:
        main(["run", "--help"])
    except SystemExit:
        pass
loaded["help"] = [m for m in ("numba", "matplotlib") if m in sys.modules]
print(json.dumps(loaded))
"""

#: A short run without figures in a fresh process; prints whether matplotlib was imported.
RUN_WITHOUT_FIGURES = """
import sys
from saht.cli import main
code = main(["run", "--env", "simple-arm", "--env-config", "low_dimensional", "--learner", "sagg-riac",
             "--episodes", "60", "--eval-every", "30", "--out", sys.argv[1], "--no-progress", "--no-figures"])
print("matplotlib" in sys.modules, "numba" in sys.modules)
sys.exit(code)
"""

#: The files of a run that differ without its figures: timings, and the list of what it wrote.
MAY_DIFFER = ("summary.json", ".lock", ".saht-manifest.json")
RUN = ["run", "--env", "simple-arm", "--env-config", "low_dimensional", "--learner", "sagg-riac"]
RUN_OPTIONS = ["--episodes", "60", "--eval-every", "30", "--no-progress"]


def _fresh(code: str, *args: str) -> subprocess.CompletedProcess:
    done = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    return done


def test_import_saht_and_the_help_load_neither_numba_nor_matplotlib():
    loaded = json.loads(_fresh(LOADED_BY_IMPORT).stdout.strip().splitlines()[-1])
    assert loaded == {"import": [], "help": []}


def test_a_run_without_figures_imports_no_matplotlib_and_numba_only_for_its_kernels(tmp_path):
    out = tmp_path / "run"
    matplotlib, numba = _fresh(RUN_WITHOUT_FIGURES, str(out)).stdout.splitlines()[-1].split()
    assert (matplotlib, numba) == ("False", "True")  # the arm's kernels are numba's
    assert (out / "summary.json").is_file() and not (out / "figures").exists()


def test_no_figures_leaves_every_other_file_as_it_is(tmp_path):
    with_figures, without = tmp_path / "with", tmp_path / "run"  # one path: config.json names it
    assert main([*RUN, *RUN_OPTIONS, "--out", str(without)]) == 0
    without.rename(with_figures)
    assert main([*RUN, *RUN_OPTIONS, "--out", str(without), "--no-figures"]) == 0
    assert sorted(p.name for p in (with_figures / "figures").iterdir())
    assert not (without / "figures").exists()
    files = sorted(p.relative_to(with_figures) for p in with_figures.rglob("*") if p.is_file())
    others = [f for f in files if f.parts[0] != "figures" and f.name not in MAY_DIFFER]
    assert [f for f in files if f.parts[0] != "figures"] == sorted(
        p.relative_to(without) for p in without.rglob("*") if p.is_file()
    )
    for name in [*others, Path("summary.json")]:
        if name.suffix == ".json":  # the clocks of the run differ (and a hash over them)
            a, b = (_untimed(json.loads((d / name).read_text())) for d in (with_figures, without))
            assert a == b, name
        else:
            assert filecmp.cmp(with_figures / name, without / name, shallow=False), name


#: Keys of a run's JSON files that hold its clocks (or a hash over them).
CLOCKS = ("clock", "content_sha256", "episodes_per_second", "saved_at", "created")


def _a_clock(key: str) -> bool:
    return key in CLOCKS or "seconds" in key or "time" in key


def _untimed(value):
    if isinstance(value, dict):
        return {k: _untimed(v) for k, v in value.items() if not _a_clock(k)}
    return [_untimed(v) for v in value] if isinstance(value, list) else value


def test_a_sweep_without_figures_passes_it_to_its_runs_and_report_draws_later(tmp_path, capsys):
    out = tmp_path / "s"
    argv = ["sweep", "--env", "simple-arm", "--env-config", "low_dimensional", "--learners", "random"]
    argv += ["--seeds", "0-1", "--episodes", "200", "--eval-every", "100", "--out", str(out)]
    assert main([*argv, "--workers", "1", "--no-progress", "--no-figures"]) == 0
    assert "2 done" in capsys.readouterr().out
    runs = sorted((out / "runs").iterdir())
    assert len(runs) == 2 and all((r / "summary.json").is_file() for r in runs)
    assert not any((r / "figures").exists() for r in runs)
    assert not list(out.rglob("*.png"))
    assert main(["report", str(out)]) == 0
    assert list(out.rglob("*.png"))


def _twice(x):
    return 2.0 * x


def _twice_plus_one(x):
    return twice(x) + 1.0


def test_a_kernel_compiles_at_its_first_call_with_the_kernels_it_calls():
    from saht.core._numeric import _Kernel, compiled

    global twice, twice_plus_one
    twice, twice_plus_one = compiled(_twice), compiled(_twice_plus_one)
    kernel = twice_plus_one
    assert isinstance(kernel, _Kernel) and kernel.__doc__ == _twice_plus_one.__doc__
    assert kernel(20.0) == 41.0
    assert not isinstance(twice, _Kernel) and not isinstance(twice_plus_one, _Kernel)  # rebound
    assert twice_plus_one.py_func is _twice_plus_one and twice(1.5) == 3.0
    assert kernel(1.0) == 3.0  # the object kept by a caller still works
    assert pickle.loads(pickle.dumps(kernel)) is twice_plus_one


def test_a_resumed_run_without_figures_draws_none_and_ends_as_an_uninterrupted_one(tmp_path):
    """``saht resume --no-figures``: a run killed while writing a checkpoint, resumed without
    figures, draws none and ends with the files of the run made in one go."""
    options = ["--episodes", "90", "--eval-every", "30", "--checkpoint-every", "30", "--no-progress"]
    reference, run_dir = tmp_path / "reference", tmp_path / "killed"
    assert main([*RUN, *options, "--out", str(reference), "--no-figures"]) == 0
    killed = subprocess.run(
        [sys.executable, "-m", "saht.cli", *RUN, *options, "--out", str(run_dir), "--no-figures"],
        env={**os.environ, "SAHT_FAULT_KILL_IN_CHECKPOINT": "60"},
        capture_output=True,
        timeout=300,
    )
    assert killed.returncode == -signal.SIGKILL and not (run_dir / "summary.json").exists()
    assert main(["resume", str(run_dir), "--no-progress", "--no-figures"]) == 0
    assert (run_dir / "summary.json").is_file() and not (run_dir / "figures").exists()
    for name in ("episodes.csv", "evaluation.csv"):
        assert (run_dir / name).read_bytes() == (reference / name).read_bytes(), name

"""docs/tutorial.md: its install block, then every ```bash and ```python block in order, in the
working directory the install block makes (beside a copy of the checkout, holding nothing but the
template environment's copy)."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TUTORIAL = ROOT / "docs" / "tutorial.md"
BLOCK = re.compile(r"^```(\w+)\n(.*?)^```$", re.MULTILINE | re.DOTALL)
#: The install block's lines that make, activate and fill the virtual environment; the fast test
#: stands the test's own interpreter (where saht is installed) in for them.
VENV_LINES = ("python3 -m venv .venv", ". .venv/bin/activate", "pip install .")


def blocks() -> list[tuple[str, str]]:
    return [(m.group(1), m.group(2)) for m in BLOCK.finditer(TUTORIAL.read_text())]


def _checkout(tmp_path: Path) -> Path:
    """A copy of the checkout the user has: what ``pip install .`` needs, and the examples."""
    checkout = tmp_path / "saht"
    checkout.mkdir()
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        if (ROOT / name).is_file():
            shutil.copy(ROOT / name, checkout / name)
    shutil.copytree(
        ROOT / "src", checkout / "src", ignore=shutil.ignore_patterns("__pycache__", "*.egg-info")
    )
    shutil.copytree(ROOT / "examples", checkout / "examples")
    return checkout


def test_the_tutorial_has_the_steps_it_promises():
    kinds = [kind for kind, _ in blocks()]
    assert set(kinds) == {"bash", "python"}
    install = blocks()[0][1]
    assert all(line in install.splitlines() for line in VENV_LINES)  # made, activated, installed
    assert "git clone" not in TUTORIAL.read_text()
    text = "\n".join(code for _, code in blocks())
    for step in (
        "saht run",
        "--import lamp_room.py",
        "saht sweep",
        "saht report",
        "saht.load",
        "policy_for",
        "reach",
        "saht render",
        "saht plot --coverage",
        "saht plot --interest",
        "normalised error",
        "raw error",
    ):
        assert step in text, step
    for image in re.findall(r"\]\((images/[^)]+)\)", TUTORIAL.read_text()):
        assert (ROOT / "docs" / image).is_file(), image


def _run_blocks(workdir: Path, env: dict) -> None:
    python: list[str] = []
    for i, (kind, code) in enumerate(blocks()[1:], start=1):
        if kind == "bash":
            done = subprocess.run(
                ["bash", "-e", "-c", code], cwd=workdir, env=env, capture_output=True, text=True
            )
            assert done.returncode == 0, f"block {i}:\n{code}\n{done.stderr}"
        elif kind == "python":  # one interpreter session: later blocks use earlier names
            python.append(code)
            done = subprocess.run(
                ["python", "-c", "\n".join(python)], cwd=workdir, env=env, capture_output=True, text=True
            )
            assert done.returncode == 0, f"block {i}:\n{code}\n{done.stderr}"


def test_every_snippet_of_the_tutorial_runs_from_the_directory_the_install_makes(tmp_path):
    checkout = _checkout(tmp_path)
    install = blocks()[0][1]
    rest = "\n".join(line for line in install.splitlines() if line not in VENV_LINES)
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    done = subprocess.run(["bash", "-e", "-c", rest], cwd=checkout, env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    workdir = tmp_path / "saht-tutorial"
    assert sorted(p.name for p in workdir.iterdir()) == ["lamp_room.py"]  # nothing else in it
    _run_blocks(workdir, env)
    for gif in ("arm.gif", "lamp.gif"):
        assert (workdir / gif).read_bytes()[:6] == b"GIF89a"


@pytest.mark.slow
def test_the_install_block_runs_as_written(tmp_path):
    """The install block exactly as written, in a copy of the checkout (pip fetches saht's
    dependencies: network and a few minutes), then the first run in the virtual environment."""
    checkout = _checkout(tmp_path)
    install = (
        blocks()[0][1]
        + "\nsaht run --env simple-arm --episodes 20 --eval-every 20 --out runs/x --no-progress\n"
    )
    done = subprocess.run(["bash", "-e", "-c", install], cwd=checkout, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-3000:]
    assert (tmp_path / "saht-tutorial" / "runs" / "x" / "summary.json").is_file()

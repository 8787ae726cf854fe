"""docs/tutorial.md: every ```bash and ```python block runs, in order, in one empty directory."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TUTORIAL = ROOT / "docs" / "tutorial.md"
BLOCK = re.compile(r"^```(\w+)\n(.*?)^```$", re.MULTILINE | re.DOTALL)


def blocks() -> list[tuple[str, str]]:
    return [(m.group(1), m.group(2)) for m in BLOCK.finditer(TUTORIAL.read_text())]


def test_the_tutorial_has_the_steps_it_promises():
    kinds = [kind for kind, _ in blocks()]
    assert set(kinds) == {"console", "bash", "python"} and kinds.count("console") == 1
    text = "\n".join(code for _, code in blocks())
    for step in (
        "saht run",
        "--import examples/lamp_room.py",
        "saht sweep",
        "saht report",
        "saht.load",
        "policy_for",
        "reach",
        "saht render",
        "saht plot --coverage",
        "saht plot --interest",
    ):
        assert step in text, step
    for image in re.findall(r"\]\((images/[^)]+)\)", TUTORIAL.read_text()):
        assert (ROOT / "docs" / image).is_file(), image


def test_every_snippet_of_the_tutorial_runs(tmp_path):
    (tmp_path / "examples").mkdir()
    shutil.copy(ROOT / "examples" / "lamp_room.py", tmp_path / "examples")
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    python: list[str] = []
    for i, (kind, code) in enumerate(blocks()):
        if kind == "bash":
            done = subprocess.run(
                ["bash", "-e", "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True
            )
            assert done.returncode == 0, f"block {i}:\n{code}\n{done.stderr}"
        elif kind == "python":  # one interpreter session: later blocks use earlier names
            python.append(code)
            script = "\n".join(python)
            done = subprocess.run(
                [sys.executable, "-c", script], cwd=tmp_path, env=env, capture_output=True, text=True
            )
            assert done.returncode == 0, f"block {i}:\n{code}\n{done.stderr}"
    gif = tmp_path / "arm.gif"
    assert gif.is_file() and gif.read_bytes()[:6] == b"GIF89a"

"""Where a run's numbers came from: the versions of Python, of saht and of the libraries that
compute them, the commit of saht's source when it runs from a git checkout, and the CPU model
(``summary.json``'s ``provenance``)."""

from __future__ import annotations

import functools
import platform
import subprocess
from importlib import metadata
from pathlib import Path

__all__ = ["PROVENANCE_PACKAGES", "cpu_model", "provenance", "source_commit"]

#: The distributions whose versions are recorded (None: not installed).
PROVENANCE_PACKAGES = ("numpy", "scipy", "numba", "pymunk", "mujoco", "gymnasium")


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo``'s ``model name`` on Linux, else what the platform
    says; ``"unknown"`` when nothing does)."""
    try:
        for line in Path("/proc/cpuinfo").read_text(errors="replace").splitlines():
            key, _, value = line.partition(":")
            if key.strip() in ("model name", "Model", "Hardware") and value.strip():
                return value.strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


def _version(name: str) -> str | None:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


def _git(root: Path, *args: str) -> str | None:
    try:
        done = subprocess.run(
            ["git", "-C", str(root), *args], capture_output=True, text=True, timeout=10, check=False
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


def source_commit(package_dir: Path | None = None) -> dict[str, str | bool | None]:
    """``{"commit": ..., "src_modified": ...}``: the commit checked out where the running saht's
    source lives (``src/saht`` of a git checkout: an editable install or ``PYTHONPATH``), and
    whether its ``src/`` differs from that commit (uncommitted changes); both None when saht runs
    from an installed copy or a tree that is not a git checkout."""
    package_dir = package_dir or Path(__file__).resolve().parents[1]
    root = package_dir.parent.parent
    if not (root / "src" / package_dir.name).is_dir() or _git(root, "rev-parse", "--show-prefix") != "":
        return {"commit": None, "src_modified": None}
    commit = _git(root, "rev-parse", "HEAD")
    status = _git(root, "status", "--porcelain", "--", "src")
    return {"commit": commit, "src_modified": None if status is None else bool(status)}


@functools.lru_cache(maxsize=1)
def provenance() -> dict[str, str | bool | None]:
    """``{"python": ..., "saht": ..., "commit": ..., "src_modified": ..., "numpy": ..., ...,
    "cpu": ...}``: the interpreter's version, saht's, the commit of its source and whether
    ``src/`` had uncommitted changes (:func:`source_commit`), each of
    :data:`PROVENANCE_PACKAGES`' installed version (None when absent), the platform and the CPU
    model."""
    versions = {name: _version(name) for name in PROVENANCE_PACKAGES}
    return {
        "python": platform.python_version(),
        "saht": _version("saht"),
        **source_commit(),
        **versions,
        "platform": platform.platform(),
        "cpu": cpu_model(),
    }

"""Checkpoints: a run's full state saved atomically in a versioned JSON + ``.npz`` format.

A checkpoint is two files in ``RUN_DIR/checkpoints/``: ``ckpt-EPISODE.npz`` (every array) and
``ckpt-EPISODE.json`` (everything else, the format version and the SHA-256 of the ``.npz``).
Each is written to a temporary file, fsynced and renamed; the JSON is written last, so a
checkpoint exists only once both files are complete, and older checkpoints are deleted only
after that. No object is pickled: learner state is a tree of JSON values and numpy arrays.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import re
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from saht.errors import CheckpointError

__all__ = [
    "FORMAT_VERSION",
    "save_checkpoint",
    "load_checkpoint",
    "latest_checkpoint",
    "flatten",
    "unflatten",
]

FORMAT_VERSION = 1
_NAME = re.compile(r"^ckpt-(\d{9})\.json$")


def flatten(tree: Any, arrays: dict[str, np.ndarray], path: str = "") -> Any:
    """Replace every numpy array in a tree of dicts/lists by a reference into ``arrays``."""
    if isinstance(tree, np.ndarray):
        arrays[path] = tree
        return {"__array__": path}
    if isinstance(tree, dict):
        return {str(k): flatten(v, arrays, f"{path}/{k}") for k, v in tree.items()}
    if isinstance(tree, (list, tuple)):
        return [flatten(v, arrays, f"{path}/{i}") for i, v in enumerate(tree)]
    if isinstance(tree, np.generic):
        return tree.item()
    return tree


def unflatten(tree: Any, arrays: dict[str, np.ndarray]) -> Any:
    """Inverse of :func:`flatten`."""
    if isinstance(tree, dict):
        if set(tree) == {"__array__"}:
            return arrays[tree["__array__"]]
        return {k: unflatten(v, arrays) for k, v in tree.items()}
    if isinstance(tree, list):
        return [unflatten(v, arrays) for v in tree]
    return tree


def _write_atomic(path: Path, data: bytes) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    dir_fd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(dir_fd)
    finally:
        os.close(dir_fd)


def save_checkpoint(directory: Path, episode: int, state: dict[str, Any], keep: int = 1) -> Path:
    """Write the checkpoint of ``episode`` atomically; then delete all but the ``keep`` newest.

    Returns:
        The path of the checkpoint's JSON file.
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    arrays: dict[str, np.ndarray] = {}
    tree = flatten(state, arrays)
    buffer = io.BytesIO()
    np.savez(buffer, **{f"a{i}": a for i, a in enumerate(arrays.values())})
    payload = buffer.getvalue()
    stem = f"ckpt-{episode:09d}"
    _write_atomic(directory / f"{stem}.npz", payload)
    _fault_injection(episode)
    meta = {
        "format_version": FORMAT_VERSION,
        "episode": episode,
        "npz_sha256": hashlib.sha256(payload).hexdigest(),
        "arrays": {key: f"a{i}" for i, key in enumerate(arrays)},
        "state": tree,
    }
    path = directory / f"{stem}.json"
    _write_atomic(path, json.dumps(meta).encode())
    for old in sorted(_checkpoints(directory))[:-keep]:
        old.unlink(missing_ok=True)
        old.with_suffix(".npz").unlink(missing_ok=True)
    return path


def _fault_injection(episode: int) -> None:
    """Test hook: ``SAHT_FAULT_KILL_IN_CHECKPOINT=EPISODE`` SIGKILLs this process half-way through
    writing that episode's checkpoint (arrays written, JSON not), to test crash safety."""
    if os.environ.get("SAHT_FAULT_KILL_IN_CHECKPOINT") == str(episode):
        import signal

        os.kill(os.getpid(), signal.SIGKILL)


def _checkpoints(directory: Path) -> list[Path]:
    if not Path(directory).is_dir():
        return []
    return sorted(p for p in Path(directory).iterdir() if _NAME.match(p.name))


def latest_checkpoint(directory: Path) -> Path | None:
    """The newest complete checkpoint's JSON file, or None."""
    found = _checkpoints(directory)
    return found[-1] if found else None


def load_checkpoint(path: Path) -> tuple[int, dict[str, Any]]:
    """Read a checkpoint; return (episode, state).

    Raises:
        CheckpointError: naming the file, if it is unreadable, corrupt, truncated, of another
            format version, or its arrays do not match their recorded hash.
    """
    path = Path(path)
    try:
        meta = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise CheckpointError(f"checkpoint {path} is unreadable or corrupt: {err}") from None
    if not isinstance(meta, dict) or meta.get("format_version") != FORMAT_VERSION:
        version = meta.get("format_version") if isinstance(meta, dict) else None
        raise CheckpointError(
            f"checkpoint {path} has format version {version!r}; this saht reads {FORMAT_VERSION}"
        )
    npz = path.with_suffix(".npz")
    try:
        payload = npz.read_bytes()
    except OSError as err:
        raise CheckpointError(f"checkpoint arrays {npz} are missing: {err}") from None
    if hashlib.sha256(payload).hexdigest() != meta.get("npz_sha256"):
        raise CheckpointError(f"checkpoint arrays {npz} are corrupt (hash mismatch)")
    try:
        with np.load(io.BytesIO(payload), allow_pickle=False) as data:
            arrays = {key: data[name] for key, name in meta["arrays"].items()}
        return int(meta["episode"]), unflatten(meta["state"], arrays)
    except (KeyError, ValueError, TypeError, zipfile.BadZipFile) as err:
        raise CheckpointError(f"checkpoint {path} is incomplete or corrupt: {err}") from None

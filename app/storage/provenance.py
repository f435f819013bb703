"""What produced a run or a model, stored with it so that a result can be traced to its rig,
its settings and the code: Gyre's version and, when it runs from a checkout, its git commit."""

from __future__ import annotations

import hashlib
import subprocess
from functools import cache
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from app.learning.transitions import TransitionSet

PACKAGE_DIR = Path(__file__).resolve().parents[2]


@cache
def code_version() -> dict[str, Any]:
    """{"version", "commit", "dirty"}: the installed version; commit and uncommitted changes
    when the code runs from a git checkout (None otherwise)."""
    try:
        version = metadata.version("gyre")
    except metadata.PackageNotFoundError:
        version = None
    # Only a checkout whose root holds the package: a venv inside some other repository is not.
    commit = _git("rev-parse", "HEAD") if (PACKAGE_DIR / ".git").exists() else None
    status = _git("status", "--porcelain", "--untracked-files=no") if commit else None
    return {"version": version, "commit": commit, "dirty": None if commit is None else bool(status)}


def transitions_digest(transitions: TransitionSet) -> str:
    """SHA-256 of the transitions a fit learned from: equal digests, equal inputs."""
    digest = hashlib.sha256()
    for name in ("start", "action", "features", "cost", "run", "index", "valid"):
        array = np.ascontiguousarray(getattr(transitions, name))
        digest.update(name.encode())
        digest.update(str(array.dtype).encode() + str(array.shape).encode())
        digest.update(array.tobytes())
    return digest.hexdigest()


def _git(*args: str) -> str | None:
    try:
        result = subprocess.run(
            ["git", *args], cwd=PACKAGE_DIR, capture_output=True, text=True, timeout=5
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return result.stdout.strip() if result.returncode == 0 else None

"""What produced a run or a model, stored with it so that a result can be traced to its rig,
its settings and the code: Gyre's version and git commit, from the checkout it runs from or, when
installed (a wheel, the Docker image: no .git), as recorded when the package was built."""

from __future__ import annotations

import hashlib
import importlib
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
    """{"version", "commit", "dirty"}: the installed version; the commit and uncommitted changes
    of the git checkout the code runs from, else those recorded at build time (None if neither)."""
    built = built_version()
    try:
        version = metadata.version("gyre")
    except metadata.PackageNotFoundError:
        version = built["version"]
    # Only a checkout whose root holds the package: a venv inside some other repository is not.
    if (PACKAGE_DIR / ".git").exists() and (commit := _git("rev-parse", "HEAD")) is not None:
        status = _git("status", "--porcelain", "--untracked-files=no")
        return {"version": version, "commit": commit, "dirty": bool(status)}
    return {"version": version, "commit": built["commit"], "dirty": built["dirty"]}


def built_version() -> dict[str, Any]:
    """What setuptools-scm wrote into app/_version.py when the package was built (None each
    without one). Its commit is the node, g + the commit id (abbreviated after a tag)."""
    try:
        record = importlib.import_module("app._version")
    except ImportError:
        return {"version": None, "commit": None, "dirty": None}
    node = record.commit
    commit = node[1:] if node and node.startswith("g") else node
    return {"version": record.version, "commit": commit, "dirty": record.dirty if node else None}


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

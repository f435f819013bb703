"""The wheel as a user gets it: built from this checkout, installed into a fresh venv, and run
from an empty directory with nothing of the checkout on the path."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

# The UI build, as the browser tests have it (Chromium: tests/conftest.py).
from tests.browser.conftest import REPO, frontend_dist  # noqa: F401


@dataclass
class Installed:
    """A venv holding only the wheel (with the study and gym extras), and where to run it."""

    bin: Path
    wheel: Path
    workdir: Path  # empty: nothing is found or written relative to the working directory
    data_home: Path  # XDG_DATA_HOME: the user's data directory is data_home/gyre
    env: dict[str, str]

    @property
    def version(self) -> str:
        return re.match(r"gyre-([^-]+)-", self.wheel.name).group(1)

    def run(self, *command: str, timeout_s: float = 900) -> subprocess.CompletedProcess:
        return subprocess.run(
            [str(self.bin / command[0]), *command[1:]],
            cwd=self.workdir,
            env=self.env,
            capture_output=True,
            text=True,
            timeout=timeout_s,
        )


def _timed(what: str, command: list[str], cwd: Path, env: dict[str, str]) -> None:
    started = time.monotonic()
    result = subprocess.run(command, cwd=cwd, env=env, capture_output=True, text=True)
    if result.returncode != 0:
        pytest.fail(f"{what} failed:\n{result.stdout[-3000:]}\n{result.stderr[-3000:]}")
    print(f"{what}: {time.monotonic() - started:.0f} s")


@pytest.fixture(scope="session")
def installed(frontend_dist: Path, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Installed]:  # noqa: F811
    root = tmp_path_factory.mktemp("wheel")
    dist, venv = root / "dist", root / "venv"
    workdir, data_home = root / "empty", root / "data-home"
    workdir.mkdir()
    # Nothing of the checkout or of the tests' settings (pip would take a checkout on the path
    # for the installed gyre): the installed package alone.
    env = {
        name: value
        for name, value in os.environ.items()
        if not name.startswith("GYRE_") and name not in ("PYTHONPATH", "VIRTUAL_ENV")
    }
    # As `python -m build` does: an sdist, and the wheel built from it (not from the checkout).
    build = [sys.executable, "-m", "build", "-o", str(dist)]
    _timed("build the wheel", build, REPO, env)
    (wheel,) = dist.glob("gyre-*.whl")
    _timed("create a venv", [sys.executable, "-m", "venv", str(venv)], root, env)
    # --no-compile: a minute less; what runs is compiled as it is first imported.
    pip = [str(venv / "bin" / "python"), "-m", "pip", "install", "--quiet", "--no-compile"]
    _timed("install the wheel", [*pip, f"{wheel}[study,gym]"], root, env)
    env |= {"XDG_DATA_HOME": str(data_home), "PATH": f"{venv / 'bin'}:{env['PATH']}"}
    yield Installed(venv / "bin", wheel, workdir, data_home, env)

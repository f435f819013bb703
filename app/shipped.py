"""What Gyre ships besides its code, the built UI and the example rig and grid files, found
where it runs: in the installed package (setup.py copies them into the wheel), or in the
checkout it runs from."""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

PACKAGE = Path(str(files("app")))
CHECKOUT = PACKAGE.parent


def _shipped(packaged: str, in_checkout: str) -> Path:
    path = PACKAGE / packaged
    return path if path.is_dir() else CHECKOUT / in_checkout


def ui_dir() -> Path:
    """The built UI: app/ui in a wheel, frontend/dist in a checkout."""
    return _shipped("ui", "frontend/dist")


def examples_dir() -> Path:
    """The example rig and grid files: app/examples in a wheel, examples/ in a checkout."""
    return _shipped("examples", "examples")


def shipped_grids() -> dict[str, Path]:
    """The study grids by name: examples/study-NAME.toml."""
    return {
        path.stem.removeprefix("study-"): path
        for path in sorted(examples_dir().glob("study-*.toml"))
    }

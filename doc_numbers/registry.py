"""The renderers of generated blocks, by name: each turns one artifact (and the block's
arguments) into the block's Markdown."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

Renderer = Callable[..., str]
RENDERERS: dict[str, Renderer] = {}


def renderer(name: str) -> Callable[[Renderer], Renderer]:
    """Register `function(artifact: Path, **args: str) -> str` as the renderer `name`."""

    def register(function: Renderer) -> Renderer:
        if name in RENDERERS:
            raise ValueError(f"two renderers named {name!r}")
        RENDERERS[name] = function
        return function

    return register


def floats(text: str) -> list[float]:
    """A block argument "1,2" as numbers."""
    return [float(item) for item in text.split(",")]


def exists(path: Path) -> Path:
    """The artifact, or FileNotFoundError naming it."""
    if not path.exists():
        raise FileNotFoundError(f"artifact {path} is missing")
    return path

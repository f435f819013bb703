"""The documents that hold generated blocks, and rendering them: what `make docs` writes and
tests/test_docs_numbers.py checks."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from doc_numbers import benchmarks, calibration, reproduce, sample_efficiency, study  # noqa: F401
from doc_numbers.blocks import Block, blocks_of, rewritten
from doc_numbers.registry import RENDERERS

ROOT = Path(__file__).resolve().parent.parent


class UnknownRenderer(ValueError):
    """A block names no renderer."""


def documents(root: Path = ROOT) -> list[Path]:
    """README.md and every docs/*.md."""
    return [root / "README.md", *sorted((root / "docs").glob("*.md"))]


def all_blocks(root: Path = ROOT) -> list[Block]:
    return [block for path in documents(root) for block in blocks_of(path)]


def render(block: Block, root: Path = ROOT) -> str:
    """The block's content as its renderer writes it from the artifact (FileNotFoundError
    when the artifact is missing)."""
    if block.name not in RENDERERS:
        raise UnknownRenderer(f"{block}: no renderer {block.name!r} (known: {sorted(RENDERERS)})")
    return block.framed(RENDERERS[block.name](root / block.artifact, **block.args))


@dataclass(frozen=True)
class Stale:
    block: Block
    expected: str


def stale(root: Path = ROOT) -> list[Stale]:
    """The blocks whose text differs from what their artifacts give."""
    found = []
    for block in all_blocks(root):
        expected = render(block, root)
        if expected != block.content:
            found.append(Stale(block, expected))
    return found


def write(root: Path = ROOT) -> list[Block]:
    """Rewrite every block from its artifact; the blocks that changed."""
    changed = stale(root)
    for path in {s.block.file for s in changed}:
        contents = {s.block.line: s.expected for s in changed if s.block.file == path}
        path.write_text(rewritten(path, contents))
    return [s.block for s in changed]

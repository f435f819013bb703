"""Generated blocks in Markdown: `<!-- generated: NAME [KEY=VALUE …] from PATH -->…<!-- end -->`.

The comments do not show on a rendered page. What lies between them is written by the block's
renderer from the artifact at PATH (relative to the repository's root), and nothing else in
the file is touched. A block whose content starts on a new line is a paragraph or table; else
it is a few words inside a sentence.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

BLOCK = re.compile(
    r"<!-- generated: (?P<name>[\w.-]+)(?P<args>(?: [\w-]+=\S+)*) from (?P<path>\S+) -->"
    r"(?P<content>.*?)<!-- end -->",
    re.DOTALL,
)
OPENING = re.compile(r"<!-- generated:")


class BlockError(ValueError):
    """A malformed block; the message names the file and the line."""


@dataclass(frozen=True)
class Block:
    """One generated block of a file: its renderer's name and arguments, its artifact, and the
    text now between its markers."""

    file: Path
    line: int
    name: str
    args: dict[str, str]
    artifact: str
    content: str
    span: tuple[int, int]

    @property
    def inline(self) -> bool:
        return not self.content.startswith("\n")

    def framed(self, text: str) -> str:
        """`text` as this block's content: on lines of its own unless the block is inline."""
        return text if self.inline else f"\n{text.strip(chr(10))}\n"

    def __str__(self) -> str:
        args = "".join(f" {k}={v}" for k, v in self.args.items())
        return f"{self.file.name}:{self.line} {self.name}{args} from {self.artifact}"


def blocks_of(path: Path) -> list[Block]:
    """The generated blocks of a Markdown file, in order; BlockError for an opening marker
    that does not parse or has no end."""
    text = path.read_text()
    found = []
    for match in BLOCK.finditer(text):
        args = dict(item.split("=", 1) for item in match["args"].split())
        line = text.count("\n", 0, match.start()) + 1
        span = match.span("content")
        found.append(Block(path, line, match["name"], args, match["path"], match["content"], span))
    if len(OPENING.findall(text)) != len(found):
        starts = {text.count("\n", 0, m.start()) + 1 for m in OPENING.finditer(text)}
        bad = sorted(starts - {b.line for b in found})
        raise BlockError(f"{path}: line {bad[0]}: a generated block without a valid opening or end")
    return found


def rewritten(path: Path, contents: dict[int, str]) -> str:
    """The file's text with the content of each block (by its line) replaced, as given."""
    text = path.read_text()
    for block in reversed(blocks_of(path)):
        if block.line in contents:
            start, end = block.span
            text = text[:start] + contents[block.line] + text[end:]
    return text

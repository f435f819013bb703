"""Parsing helpers shared by CLI commands: pairs of numbers given as "A,B"."""

from __future__ import annotations

import typer


def parse_pair(text: str, name: str, kind: type = float) -> tuple:
    """Parse "A,B" into two numbers, or fail with a message naming the option."""
    parts = [p.strip() for p in text.split(",")]
    try:
        if len(parts) != 2:
            raise ValueError
        return kind(parts[0]), kind(parts[1])
    except ValueError:
        raise typer.BadParameter(
            f"expected two numbers as A,B, got {text!r}", param_hint=name
        ) from None

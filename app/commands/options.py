"""Parsing helpers shared by CLI commands: pairs of numbers given as "A,B", lists of ids given
as "1,2,5"."""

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


def parse_ids(text: str, name: str, largest: int) -> list[int]:
    """Parse "1,2,5" into at least one id, each from 1 to `largest` (a database's ids), or fail
    with a message naming the option."""
    try:
        ids = [int(part) for part in text.split(",") if part.strip()]
    except ValueError:
        raise typer.BadParameter(f"expected ids like 1,2, got {text!r}", param_hint=name) from None
    if not ids:
        raise typer.BadParameter("give at least one id, like 1,2", param_hint=name)
    if wrong := [one for one in ids if not 1 <= one <= largest]:
        raise typer.BadParameter(
            f"ids are from 1 to {largest}, got {', '.join(map(str, wrong))}", param_hint=name
        )
    return ids

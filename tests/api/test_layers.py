"""The layering of ARCHITECTURE.md, held by the code: routes reach no further than the service."""

from __future__ import annotations

import ast
from pathlib import Path

import app.api

API = Path(app.api.__file__).parent


def reaches(attribute: str) -> list[str]:
    """Where app/api reads `attribute` off anything (`rig.loop`, `rig.loop.clock`, …)."""
    found = []
    for path in sorted(API.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Attribute) and node.attr == attribute:
                found.append(f"{path.relative_to(API.parent.parent)}:{node.lineno}")
    return found


def test_no_route_reaches_the_loop() -> None:
    """The loop is the service's: a route asks the service (estop, thresholds, frames)."""
    assert reaches("loop") == []

"""`gyre reproduce`'s Table 1 (the README), from the results.json it writes."""

from __future__ import annotations

import json
from pathlib import Path

from app.experiments.reproduce import exploration_line, table1_lines
from app.learning.jsonable import from_json
from app.learning.threshold import format_theta
from doc_numbers.registry import exists, renderer


def load(path: Path) -> dict:
    return json.loads(exists(path).read_text())


@renderer("reproduce.table1")
def table1(path: Path) -> str:
    """Our Table 1 beside the paper's, and what the exploration policy did."""
    results = load(path)
    return "\n".join([*table1_lines(results), "", exploration_line(results) + "."])


@renderer("reproduce.seed")
def seed(path: Path) -> str:
    """One seed's θ, and R̄ and R̂ at α = 1, in a few words."""
    rows = {row["alpha"]: row for row in load(path)["alphas"]}
    one = rows[1.0]
    return (
        f"θ {format_theta(from_json(one['theta']))}; α = 1: R̄ {one['r_bar']:.2f}, "
        f"R̂ {one['r_hat']:.2f}"
    )

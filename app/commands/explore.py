"""`gyre explore`: record an exploration schedule on the simulated rig into a transitions CSV."""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from app.commands.progress import QuietOption, progress_bars
from app.control.schedules import (
    check_revolutions,
    constant_schedule,
    paper_schedule,
    parse_plan,
    random_schedule,
)
from app.experiments.dataset import write_transitions_csv
from app.experiments.runs import explore as record
from app.vision.features import FEATURE_NAMES


class ScheduleKind(StrEnum):
    PAPER = "paper"
    RANDOM = "random"
    CONSTANT = "constant"
    PLAN = "plan"


def build_schedule(
    kind: ScheduleKind,
    runs: int,
    k_min: int,
    k_max: int,
    revolutions: int,
    p_a1: float,
    action: str,
    plan: str | None,
    seed: int,
) -> list[list[str]]:
    """The runs of a schedule, each a list of action names, one per revolution.

    All runs together hold at most MAX_REVOLUTIONS, checked before any run is built.
    """
    if kind is ScheduleKind.PAPER:
        return paper_schedule(runs, k_min, k_max)
    if kind in (ScheduleKind.RANDOM, ScheduleKind.CONSTANT):
        check_revolutions(runs * revolutions, f"{runs} runs of {revolutions}")
    if kind is ScheduleKind.RANDOM:
        return [random_schedule(revolutions, p_a1, seed + run) for run in range(runs)]
    if kind is ScheduleKind.CONSTANT:
        if action not in ("a0", "a1"):
            raise ValueError(f"--action must be a0 or a1, got {action!r}")
        return [constant_schedule(action, revolutions) for _ in range(runs)]
    if not plan:
        raise ValueError("--plan is required with --schedule plan")
    actions = parse_plan(plan, ("a0", "a1"))
    check_revolutions(runs * len(actions), f"{runs} runs of the plan")
    return [actions] * runs


def explore(
    out: Annotated[Path, typer.Option(help="CSV file to write the transitions to.")],
    schedule: Annotated[ScheduleKind, typer.Option(help="Exploration schedule.")] = (
        ScheduleKind.PAPER
    ),
    runs: Annotated[int, typer.Option(min=1, help="Runs, each from rest.")] = 2,
    k_min: Annotated[int, typer.Option(min=1, help="Paper schedule: first k.")] = 1,
    k_max: Annotated[int, typer.Option(min=1, help="Paper schedule: last k.")] = 10,
    revolutions: Annotated[int, typer.Option(min=1, help="Random/constant: per run.")] = 250,
    p_a1: Annotated[float, typer.Option(min=0.0, max=1.0, help="Random: P(a1).")] = 0.5,
    action: Annotated[str, typer.Option(help="Constant: a0 or a1.")] = "a1",
    plan: Annotated[str | None, typer.Option(help='Plan: e.g. "a1*20,a0*15".')] = None,
    seed: Annotated[int, typer.Option(help="Seed of the rig (and of a random schedule).")] = 0,
    quiet: QuietOption = False,
) -> None:
    """Record an exploration on the simulated rig; each run starts from rest."""
    try:
        runs_of_actions = build_schedule(
            schedule, runs, k_min, k_max, revolutions, p_a1, action, plan, seed
        )
    except ValueError as error:
        raise typer.BadParameter(str(error)) from None
    with progress_bars(quiet) as progress:
        transitions = record(
            runs_of_actions, seed=seed, feature_names=FEATURE_NAMES, progress=progress
        )
    write_transitions_csv(transitions, out)
    typer.echo(
        f"{len(transitions)} transitions ({int(transitions.usable().sum())} valid) "
        f"in {len(runs_of_actions)} runs → {out}"
    )

"""`gyre evaluate`: run a policy on the simulated rig from rest and report H̄, C̄ and R̄."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated

import typer

from app.commands.progress import QuietOption, progress_bars
from app.control.schedules import MAX_REVOLUTIONS
from app.experiments.runs import evaluate as run_evaluation
from app.learning import ConstantPolicy, FittedModel, Policy, ThresholdPolicy


def choose_policy(threshold: float | None, constant: str | None, model: Path | None) -> Policy:
    """Exactly one of a threshold θ, a constant action, or a fitted model's policy."""
    given = [x is not None for x in (threshold, constant, model)]
    if sum(given) != 1:
        raise typer.BadParameter("give exactly one of --threshold, --constant, --model")
    if threshold is not None:
        return ThresholdPolicy(threshold)
    if constant is not None:
        if constant not in ("a0", "a1"):
            raise typer.BadParameter("must be a0 or a1", param_hint="--constant")
        return ConstantPolicy(int(constant[1]))
    try:
        return FittedModel.from_dict(json.loads(model.read_text())).policy()
    except (OSError, ValueError, KeyError) as error:
        raise typer.BadParameter(f"cannot read the model: {error}", param_hint="--model") from None


def evaluate(
    threshold: Annotated[float | None, typer.Option(help="a1 while H̄ < θ (px).")] = None,
    constant: Annotated[str | None, typer.Option(help="Always a0 or always a1.")] = None,
    model: Annotated[Path | None, typer.Option(help="Model JSON from `gyre fit --out`.")] = None,
    revolutions: Annotated[
        int, typer.Option(min=1, max=MAX_REVOLUTIONS, help="Revolutions to run.")
    ] = 1000,
    alpha: Annotated[float, typer.Option(min=0.0, help="α for R̄ = H̄ − αC̄.")] = 1.0,
    seed: Annotated[int, typer.Option(help="Seed of the rig.")] = 0,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON with the time series.")] = (
        False
    ),
    quiet: QuietOption = False,
) -> None:
    """Run a policy from rest and measure its average height, cost and performance."""
    policy = choose_policy(threshold, constant, model)
    with progress_bars(quiet) as progress:
        progress.start("evaluate", revolutions)
        evaluation = run_evaluation(policy, revolutions, seed, progress=progress)
    summary = evaluation.summary(alpha)
    if as_json:
        document = {
            "alpha": alpha,
            "h_bar": summary.h_bar,
            "c_bar": summary.c_bar,
            "r_bar": summary.r_bar,
            "revolutions": revolutions,
            "valid_revolutions": summary.revolutions,
            "series": {
                "h_bar": [None if math.isnan(h) else h for h in evaluation.h_bars.tolist()],
                "action": evaluation.actions.tolist(),
            },
        }
        typer.echo(json.dumps(document))
        return
    typer.echo(
        f"H̄ {summary.h_bar:.2f} px  C̄ {summary.c_bar:.2f}  R̄ {summary.r_bar:.2f} "
        f"(α = {alpha:g}, {summary.revolutions} valid of {revolutions} revolutions)"
    )

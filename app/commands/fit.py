"""`gyre fit`: ground states, estimate the MDP and solve it for a cost multiplier α."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from app.commands.progress import QuietOption, progress_bars
from app.experiments.dataset import read_transitions_csv
from app.learning import fit_model
from app.learning.fit import MAX_SEEDS, MAX_STATES
from app.learning.grounding import GROUNDING_METHODS, GroundingMethod
from app.learning.threshold import format_theta
from app.vision.features import feature_columns


def fit(
    data: Annotated[Path, typer.Argument(help="Transitions CSV from `gyre explore`.")],
    alpha: Annotated[float, typer.Option(min=0.0, help="Relative cost of control α.")] = 1.0,
    states: Annotated[
        int, typer.Option(min=1, max=MAX_STATES, help="Number of grounded states N_s.")
    ] = 10,
    seeds: Annotated[
        int, typer.Option(min=1, max=MAX_SEEDS, help="k-means seeds to average θ over.")
    ] = 5,
    method: Annotated[str, typer.Option(help="kmeans, uniform or product.")] = "kmeans",
    features: Annotated[
        str,
        typer.Option(
            help="Comma-separated state features: h_bar, h_std, phase, h_slope, prev_action."
        ),
    ] = "h_bar",
    n_init: Annotated[
        int,
        typer.Option(
            min=1, help="k-means restarts per seed (over more than H̄: on H̄ alone k-means is exact)."
        ),
    ] = 10,
    as_json: Annotated[bool, typer.Option("--json", help="Print the whole model as JSON.")] = False,
    out: Annotated[Path | None, typer.Option(help="Also write the model JSON here.")] = None,
    quiet: QuietOption = False,
) -> None:
    """Fit the paper's model to recorded transitions and print θ, R̂ and the policy."""
    if method not in GROUNDING_METHODS:
        raise typer.BadParameter(f"must be one of {', '.join(GROUNDING_METHODS)}", "--method")
    grounding: GroundingMethod = method  # type: ignore[assignment]
    try:
        columns = feature_columns(name.strip() for name in features.split(",") if name.strip())
    except ValueError as error:
        raise typer.BadParameter(str(error), param_hint="--features") from None
    try:
        transitions = read_transitions_csv(data, columns)
        with progress_bars(quiet) as progress:
            model = fit_model(
                transitions,
                alpha,
                states,
                grounding,
                tuple(range(seeds)),
                n_init=n_init,
                progress=progress,
                features=columns,
            )
    except (OSError, ValueError) as error:
        typer.echo(f"fit failed: {error}", err=True)
        raise typer.Exit(1) from None
    document = model.to_dict()
    if out is not None:
        out.write_text(json.dumps(document))
    if as_json:
        typer.echo(json.dumps(document))
        return
    typer.echo(
        f"α = {alpha:g}, N_s = {model.n_states}, features {', '.join(columns)}, "
        f"{model.n_transitions} transitions"
    )
    for m in model.seed_models:
        centers = " ".join(f"{c:.1f}" for c in m.grounding.centers[:, 0])
        policy = "".join(str(a) if a >= 0 else "-" for a in m.solution.policy)
        typer.echo(
            f"  seed {m.seed}: θ {format_theta(m.threshold.theta)}  gain {m.solution.gain:.2f}  "
            f"policy {policy}  centres {centers}"
        )
    if model.is_threshold:
        typer.echo(f"θ = {format_theta(model.theta)}, R̂ = {model.r_hat:.2f}")
    else:
        typer.echo(f"no threshold on H̄: a state table, R̂ = {model.policy_r_hat:.2f} (seed 0)")

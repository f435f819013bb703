"""`gyre reproduce`: the paper's experiment end to end, Table 1 and Figures 2–4 side by side."""

from __future__ import annotations

import itertools
import json
import math
import time
from dataclasses import asdict, dataclass
from functools import partial
from pathlib import Path

import numpy as np

from app.control.schedules import paper_schedule
from app.experiments.figures import performance_figure, trace_figure, transitions_figure
from app.experiments.runs import Evaluation, evaluate_many, explore
from app.learning import FittedModel, ThresholdPolicy, TransitionSet, fit_model
from app.learning.jsonable import from_json, to_json
from app.learning.threshold import format_theta
from app.progress import SILENT, Progress
from app.rig.config import LOOP_PERIOD_S

ALPHAS = (0.0, 1.0, 2.0)
TRACE_REVOLUTIONS = 60
# Table 1 of the paper: θ, H̄, C̄, R̄ and R̂ for each α.
PAPER_TABLE1 = {
    0.0: (math.inf, 28.36, 5.00, 28.36, 28.43),
    1.0: (27.86, 26.54, 3.05, 23.49, 24.77),
    2.0: (27.18, 25.13, 2.28, 20.09, 21.44),
}


@dataclass(frozen=True)
class ReproduceSettings:
    """Sizes of the experiment; the defaults are the paper's, `QUICK` a smoke run.

    The oracle (the best fixed threshold for each α) is searched coarse to fine: a grid of
    `oracle_thresholds` over the explored H̄, then `oracle_refine` more between the best and
    each neighbour — θ to a quarter of the grid step (0.9 px, as fine as 30 evenly spaced
    thresholds) in 15 evaluations instead of 30.
    """

    runs: int = 2
    k_min: int = 1
    k_max: int = 10
    revolutions: int = 1000
    oracle_thresholds: int = 8
    oracle_refine: int = 3
    n_states: int = 10
    seeds: tuple[int, ...] = (0, 1, 2, 3, 4)
    workers: int = 2


QUICK = ReproduceSettings(runs=1, k_max=6, revolutions=60)


def reproduce(
    out: Path,
    seed: int = 0,
    settings: ReproduceSettings | None = None,
    progress: Progress = SILENT,
) -> dict:
    """Run everything and write results.json, table1.md and the three figures into `out`."""
    settings = settings or ReproduceSettings()
    started = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    schedule = paper_schedule(settings.runs, settings.k_min, settings.k_max)
    transitions = explore(schedule, seed=seed, workers=settings.workers, progress=progress)
    progress.start("fit", len(ALPHAS))
    models = {}
    for alpha in ALPHAS:
        models[alpha] = fit_model(transitions, alpha, settings.n_states, seeds=settings.seeds)
        progress.advance()

    usable = transitions.usable()
    low, high = np.percentile(transitions.start[usable, 0], [1, 99])
    thresholds = [*np.linspace(low, high, settings.oracle_thresholds), math.inf]
    controllers = [models[a].policy() for a in ALPHAS]
    controllers += [schedule[0], *(ThresholdPolicy(t) for t in thresholds)]
    evaluate = partial(
        evaluate_many,
        revolutions=settings.revolutions,
        seed=seed,
        workers=settings.workers,
        keep_frames=8 * TRACE_REVOLUTIONS,
        progress=progress,
    )
    evaluations = evaluate(controllers)
    fitted, exploration = evaluations[: len(ALPHAS)], evaluations[len(ALPHAS)]
    oracle = dict(zip(thresholds, evaluations[len(ALPHAS) + 1 :], strict=True))
    finer = refined_thresholds(oracle, settings.oracle_refine)
    finer_evaluations = evaluate([ThresholdPolicy(t) for t in finer], phase="refine oracle")
    oracle |= zip(finer, finer_evaluations, strict=True)
    oracle = dict(sorted(oracle.items()))
    results = {
        "seed": seed,
        "settings": asdict(settings),
        "transitions": int(usable.sum()),
        "alphas": [
            _alpha_result(a, models[a], evaluation, oracle)
            for a, evaluation in zip(ALPHAS, fitted, strict=True)
        ],
        "exploration": asdict(exploration.summary(0.0)) | {"r_bar": None},
        "oracle": [
            {"theta": to_json(theta), "h_bar": s.h_bar, "c_bar": s.c_bar}
            for theta, s in ((t, e.summary(0.0)) for t, e in oracle.items())
        ],
    }
    progress.start("figures", 1)
    results["seconds"] = round(time.perf_counter() - started, 1)
    _write_outputs(out, results, transitions, fitted, exploration)
    progress.advance()
    return results


def refined_thresholds(oracle: dict[float, Evaluation], per_side: int) -> list[float]:
    """`per_side` thresholds evenly between each α's best threshold of a sorted grid and each of
    its finite neighbours; none where the best is +∞ (a1 always, beyond every finite θ)."""
    grid = sorted(t for t in oracle if math.isfinite(t))
    finer: set[float] = set()
    for alpha in ALPHAS:
        best = max(oracle, key=lambda t: oracle[t].summary(alpha).r_bar)
        if not math.isfinite(best):
            continue
        i = grid.index(best)
        around = grid[max(i - 1, 0) : i + 2]
        for a, b in itertools.pairwise(around):
            finer.update(np.linspace(a, b, per_side + 2)[1:-1].tolist())
    return sorted(finer - set(oracle))


def _alpha_result(
    alpha: float, model: FittedModel, evaluation: Evaluation, oracle: dict[float, Evaluation]
) -> dict:
    summary = evaluation.summary(alpha)
    best = max(oracle, key=lambda t: oracle[t].summary(alpha).r_bar)
    return {
        "alpha": alpha,
        "theta": to_json(model.theta),
        "h_bar": summary.h_bar,
        "c_bar": summary.c_bar,
        "r_bar": summary.r_bar,
        "r_hat": model.r_hat,
        "oracle_theta": to_json(best),
        "oracle_r_bar": oracle[best].summary(alpha).r_bar,
        "oracle_a1_always": bool(oracle[best].actions.all()),
        "models": model.to_dict()["seed_models"],
    }


def _write_outputs(
    out: Path,
    results: dict,
    transitions: TransitionSet,
    fitted: list[Evaluation],
    exploration: Evaluation,
) -> None:
    (out / "results.json").write_text(json.dumps(results, indent=2))
    (out / "table1.md").write_text(table1_markdown(results))
    transitions_figure(transitions, out / "fig2_transitions.png")
    measured = {"exploration π_E": (exploration.summary(0).h_bar, exploration.summary(0).c_bar)}
    for alpha, evaluation in zip(ALPHAS, fitted, strict=True):
        s = evaluation.summary(0.0)
        measured[f"π*{alpha:g} (α = {alpha:g})"] = (s.h_bar, s.c_bar)
    performance_figure(measured, out / "fig3_performance_vs_alpha.png")
    trace = fitted[ALPHAS.index(1.0)]
    action_of_frame = np.repeat(trace.actions[:TRACE_REVOLUTIONS], 8)[: len(trace.frame_h)]
    trace_figure(trace.frame_h, action_of_frame, LOOP_PERIOD_S, out / "fig4_trace.png")


def _fmt(value: float | str | None) -> str:
    """A number of results.json for the table: θ = None (NaN) is "no single threshold"."""
    return format_theta(from_json(value))


def _oracle_theta(row: dict) -> str:
    """The best fixed θ; where its run never chose a0, every higher θ ties with it (θ = ∞ too)."""
    theta = from_json(row["oracle_theta"])
    if row["oracle_a1_always"] and math.isfinite(theta):
        return f"a1 always (θ ≥ {format_theta(theta)})"
    return format_theta(theta)


def table1_rows(results: dict) -> list[str]:
    """Our Table 1 beside the paper's, with the best fixed threshold found by the sweep, as
    Markdown lines (the README's table is these, from docs/figures/results.json)."""
    lines = [
        "| α | θ | H̄ | C̄ | R̄ | R̂ | paper θ | paper H̄ | paper C̄ | paper R̄ | paper R̂ "
        "| best fixed θ | its R̄ |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for row in results["alphas"]:
        paper = PAPER_TABLE1[row["alpha"]]
        ours = [row[k] for k in ("theta", "h_bar", "c_bar", "r_bar", "r_hat")]
        cells = [f"{row['alpha']:g}", *map(_fmt, ours), *map(_fmt, paper)]
        cells += [_oracle_theta(row), _fmt(row["oracle_r_bar"])]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def exploration_line(results: dict) -> str:
    e = results["exploration"]
    return f"Exploration policy: H̄ {e['h_bar']:.2f}, C̄ {e['c_bar']:.2f}"


def table1_markdown(results: dict) -> str:
    """table1.md: the table, and what the exploration policy did and the run cost."""
    lines = [*table1_rows(results), ""]
    lines.append(
        f"{exploration_line(results)}; {results['transitions']} transitions; "
        f"{results['seconds']} s."
    )
    return "\n".join(lines) + "\n"

"""`gyre reproduce`: the paper's experiment end to end, Table 1 and Figures 2–4 side by side."""

from __future__ import annotations

import itertools
import json
import math
import time
from dataclasses import asdict, dataclass
from functools import partial
from pathlib import Path
from typing import Protocol

import numpy as np

from app.control.schedules import paper_schedule
from app.experiments.figures import performance_figure, trace_figure, transitions_figure
from app.experiments.runs import Evaluation, evaluate_many, explore
from app.learning import FittedModel, ThresholdPolicy, TransitionSet, fit_model
from app.learning.jsonable import from_json, to_json
from app.learning.threshold import format_theta
from app.progress import SILENT, Progress
from app.rig.config import LOOP_PERIOD_S, RigConfig

ALPHAS = (0.0, 1.0, 2.0)
TRACE_REVOLUTIONS = 60
# Table 1 of the paper: θ, H̄, C̄, R̄ and R̂ for each α.
PAPER_TABLE1 = {
    0.0: (math.inf, 28.36, 5.00, 28.36, 28.43),
    1.0: (27.86, 26.54, 3.05, 23.49, 24.77),
    2.0: (27.18, 25.13, 2.28, 20.09, 21.44),
}
# Our columns, the paper's, then the best fixed threshold the sweep found.
TABLE1_COLUMNS = (
    *("α", "θ", "H̄", "C̄", "R̄", "R̂"),
    *("paper θ", "paper H̄", "paper C̄", "paper R̄", "paper R̂"),
    *("best fixed θ", "its R̄"),
)
# A cell of a row whose step has not come yet.
PENDING = "…"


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


class Findings(Protocol):
    """What the experiment has found, told as each step completes (the server's experiment job
    stores it, so that its page fills in Table 1 and Figure 3). `results` is results.json's dict
    so far: a row's keys appear as they become known. It changes after the call: copy what you
    keep."""

    def explored(self, results: dict, transitions: TransitionSet) -> None:
        """The exploration's transitions are recorded (`results["transitions"]`)."""
        ...

    def fitted(self, results: dict, alpha: float, model: FittedModel) -> None:
        """The model of α is fitted (its row's θ, R̂ and seed models)."""
        ...

    def evaluated(self, results: dict) -> None:
        """An evaluation arrived (a policy's H̄, C̄ and R̄, the exploration policy's, a fixed
        threshold's), or the best fixed threshold of each α was found from those so far."""
        ...


class Unheard:
    """Findings told to no one: `reproduce` writes them to files at the end."""

    def explored(self, results: dict, transitions: TransitionSet) -> None:
        pass

    def fitted(self, results: dict, alpha: float, model: FittedModel) -> None:
        pass

    def evaluated(self, results: dict) -> None:
        pass


UNHEARD = Unheard()


@dataclass(frozen=True)
class Experiment:
    """What the experiment found: results.json's dict (without its duration) and what the
    figures draw."""

    results: dict
    transitions: TransitionSet
    fitted: list[Evaluation]
    exploration: Evaluation


def reproduce(
    out: Path,
    seed: int = 0,
    settings: ReproduceSettings | None = None,
    progress: Progress = SILENT,
    config: RigConfig | None = None,
) -> dict:
    """Run everything on the simulated rig `config` (default `RigConfig()`) and write
    results.json (naming the rig), table1.md and the three figures into `out`."""
    started = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    experiment = run_experiment(seed, settings, progress, config=config)
    progress.start("figures", 1)
    rig = (config or RigConfig()).name
    results = experiment.results | {"rig": rig, "seconds": round(time.perf_counter() - started, 1)}
    _write_outputs(out, results, experiment)
    progress.advance()
    return results


def run_experiment(
    seed: int = 0,
    settings: ReproduceSettings | None = None,
    progress: Progress = SILENT,
    findings: Findings = UNHEARD,
    config: RigConfig | None = None,
) -> Experiment:
    """Explore with the paper's schedule, fit α = 0, 1, 2, evaluate each policy, the exploration
    policy and the fixed thresholds (the oracle), all on the simulated rig `config` (by default
    `RigConfig()`, the rig `gyre reproduce` runs), telling `findings` each step's results."""
    settings = settings or ReproduceSettings()
    schedule = paper_schedule(settings.runs, settings.k_min, settings.k_max)
    rows = [{"alpha": alpha} for alpha in ALPHAS]
    results: dict = {"seed": seed, "settings": asdict(settings), "alphas": rows, "oracle": []}
    explored = explore(
        schedule, seed=seed, workers=settings.workers, progress=progress, config=config
    )
    usable = explored.usable()
    results["transitions"] = int(usable.sum())
    findings.explored(results, explored)
    progress.start("fit", len(ALPHAS))
    models = {}
    for alpha, row in zip(ALPHAS, rows, strict=True):
        model = models[alpha] = fit_model(explored, alpha, settings.n_states, seeds=settings.seeds)
        row |= {
            "theta": to_json(model.theta),
            "r_hat": model.r_hat,
            "models": model.to_dict()["seed_models"],
        }
        progress.advance()
        findings.fitted(results, alpha, model)

    low, high = np.percentile(explored.start[usable, 0], [1, 99])
    thresholds = [*np.linspace(low, high, settings.oracle_thresholds), math.inf]
    controllers = [models[a].policy() for a in ALPHAS]
    controllers += [schedule[0], *(ThresholdPolicy(t) for t in thresholds)]
    seen: dict[float, Evaluation] = {}  # the fixed thresholds evaluated so far

    def measured(positions: list[int], evaluation: Evaluation) -> None:
        for i in positions:
            if i < len(ALPHAS):
                rows[i] |= _measured(ALPHAS[i], evaluation)
            elif i == len(ALPHAS):
                results["exploration"] = asdict(evaluation.summary(0.0)) | {"r_bar": None}
            else:
                seen[thresholds[i - len(ALPHAS) - 1]] = evaluation
        results["oracle"] = _oracle_rows(seen)
        findings.evaluated(results)

    evaluate = partial(
        evaluate_many,
        revolutions=settings.revolutions,
        seed=seed,
        workers=settings.workers,
        keep_frames=8 * TRACE_REVOLUTIONS,
        progress=progress,
        config=config,
    )
    evaluations = evaluate(controllers, on_result=measured)
    fitted, exploration = evaluations[: len(ALPHAS)], evaluations[len(ALPHAS)]
    oracle = dict(zip(thresholds, evaluations[len(ALPHAS) + 1 :], strict=True))
    _best_fixed(rows, oracle)
    findings.evaluated(results)
    finer = refined_thresholds(oracle, settings.oracle_refine)

    def refined(positions: list[int], evaluation: Evaluation) -> None:
        seen.update((finer[i], evaluation) for i in positions)
        results["oracle"] = _oracle_rows(seen)
        findings.evaluated(results)

    finer_evaluations = evaluate(
        [ThresholdPolicy(t) for t in finer], phase="refine oracle", on_result=refined
    )
    oracle |= zip(finer, finer_evaluations, strict=True)
    oracle = dict(sorted(oracle.items()))
    _best_fixed(rows, oracle)
    findings.evaluated(results)
    return Experiment(results, explored, fitted, exploration)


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


def _measured(alpha: float, evaluation: Evaluation) -> dict:
    """A row's H̄, C̄ and R̄ at its own α."""
    summary = evaluation.summary(alpha)
    return {"h_bar": summary.h_bar, "c_bar": summary.c_bar, "r_bar": summary.r_bar}


def _oracle_rows(oracle: dict[float, Evaluation]) -> list[dict]:
    """Each fixed threshold's H̄ and C̄, by θ."""
    summaries = ((theta, oracle[theta].summary(0.0)) for theta in sorted(oracle))
    return [{"theta": to_json(t), "h_bar": s.h_bar, "c_bar": s.c_bar} for t, s in summaries]


def _best_fixed(rows: list[dict], oracle: dict[float, Evaluation]) -> None:
    """Each row's best fixed threshold (the first of a tie, in `oracle`'s order) and its R̄."""
    for row in rows:
        alpha = row["alpha"]
        best = max(oracle, key=lambda t: oracle[t].summary(alpha).r_bar)
        row |= {
            "oracle_theta": to_json(best),
            "oracle_r_bar": oracle[best].summary(alpha).r_bar,
            "oracle_a1_always": bool(oracle[best].actions.all()),
        }


def _write_outputs(out: Path, results: dict, experiment: Experiment) -> None:
    (out / "results.json").write_text(json.dumps(results, indent=2))
    (out / "table1.md").write_text(table1_markdown(results))
    transitions_figure(experiment.transitions, out / "fig2_transitions.png")
    performance_figure(
        {line.label: (line.h_bar, line.c_bar) for line in figure3_policies(results)},
        out / "fig3_performance_vs_alpha.png",
    )
    trace = experiment.fitted[ALPHAS.index(1.0)]
    action_of_frame = np.repeat(trace.actions[:TRACE_REVOLUTIONS], 8)[: len(trace.frame_h)]
    trace_figure(trace.frame_h, action_of_frame, LOOP_PERIOD_S, out / "fig4_trace.png")


@dataclass(frozen=True)
class PolicyLine:
    """A policy of Figure 3: R̄ = H̄ − αC̄ over α from its measured H̄ and C̄; `alpha` is the one a
    fitted policy was fitted for (None: the exploration policy π_E)."""

    label: str
    alpha: float | None
    h_bar: float
    c_bar: float


def figure3_policies(results: dict) -> list[PolicyLine]:
    """Figure 3's policies evaluated so far: the exploration policy, then π*_α for each α."""
    lines = []
    if "exploration" in results:
        e = results["exploration"]
        lines.append(PolicyLine("exploration π_E", None, e["h_bar"], e["c_bar"]))
    for row in results["alphas"]:
        if "h_bar" in row:
            alpha = row["alpha"]
            label = f"π*{alpha:g} (α = {alpha:g})"
            lines.append(PolicyLine(label, alpha, row["h_bar"], row["c_bar"]))
    return lines


def _fmt(value: float | str | None) -> str:
    """A number of results.json for the table: θ = None (NaN) is "no single threshold"."""
    return format_theta(from_json(value))


def _cell(row: dict, key: str) -> str:
    return _fmt(row[key]) if key in row else PENDING


def _oracle_theta(row: dict) -> str:
    """The best fixed θ; where its run never chose a0, every higher θ ties with it (θ = ∞ too)."""
    if "oracle_theta" not in row:
        return PENDING
    theta = from_json(row["oracle_theta"])
    if row["oracle_a1_always"] and math.isfinite(theta):
        return f"a1 always (θ ≥ {format_theta(theta)})"
    return format_theta(theta)


def table1_rows(results: dict) -> list[list[str]]:
    """Table 1's cells (TABLE1_COLUMNS), ours beside the paper's; PENDING where not yet known."""
    rows = []
    for row in results["alphas"]:
        paper = PAPER_TABLE1[row["alpha"]]
        ours = [_cell(row, k) for k in ("theta", "h_bar", "c_bar", "r_bar", "r_hat")]
        cells = [f"{row['alpha']:g}", *ours, *map(_fmt, paper)]
        rows.append([*cells, _oracle_theta(row), _cell(row, "oracle_r_bar")])
    return rows


def table1_lines(results: dict) -> list[str]:
    """Table 1 as Markdown lines (the README's table is these, from docs/figures/results.json)."""
    return [
        "| " + " | ".join(TABLE1_COLUMNS) + " |",
        "|" + "---|" * len(TABLE1_COLUMNS),
        *("| " + " | ".join(cells) + " |" for cells in table1_rows(results)),
    ]


def exploration_line(results: dict) -> str:
    e = results["exploration"]
    return f"Exploration policy: H̄ {e['h_bar']:.2f}, C̄ {e['c_bar']:.2f}"


def table1_markdown(results: dict) -> str:
    """table1.md: the table, and what the exploration policy did and the run cost."""
    lines = [*table1_lines(results), ""]
    lines.append(
        f"{exploration_line(results)}; {results['transitions']} transitions; "
        f"{results['seconds']} s."
    )
    return "\n".join(lines) + "\n"

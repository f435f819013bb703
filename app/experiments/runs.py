"""The paper's experiment on the simulated rig: explore, fit, evaluate (section 4, Table 1)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from joblib import Parallel, delayed

from app.control.events import LoopEvent, RevolutionEvent
from app.control.programs import Mode, PolicyProgram, Program, ScheduleProgram
from app.experiments.dataset import transitions_from_revolutions
from app.learning import EvaluationSummary, Policy, TransitionSet, summarize
from app.progress import SILENT, Progress
from app.rig.config import RigConfig
from app.rig.simulate import SimSession, sim_session

EVALUATION_REVOLUTIONS = 1000
# Rig seeds of exploration runs count from 0; evaluations use this one.
EVALUATION_RUN = 100
# The largest seed of an experiment whose every run's rig seed is 32-bit ([sim] seed).
MAX_SEED = (2**32 - 1 - EVALUATION_RUN) // 1000


def run_seed(seed: int, run: int) -> int:
    """The rig seed of one run of an experiment, so runs differ but repeat for a seed."""
    return 1000 * seed + run


def counting_revolutions(session: SimSession, progress: Progress) -> SimSession:
    """The session, reporting one step of progress per revolution of a program."""

    def count(event: LoopEvent) -> None:
        if isinstance(event, RevolutionEvent) and event.program is not None:
            progress.advance()

    session.loop.subscribe(count)
    return session


def explore_run(
    program: Sequence[str] | Program,
    seed: int,
    run: int,
    progress: Progress = SILENT,
    config: RigConfig | None = None,
) -> list:
    """The revolutions of one exploration run, on a fresh rig from rest (`config`: the simulated
    rig, by default `RigConfig()`): a schedule's actions, or an exploration program (one that
    chooses as it goes)."""
    session = counting_revolutions(sim_session(seed=run_seed(seed, run), config=config), progress)
    if isinstance(program, Sequence):
        program = ScheduleProgram(list(program), label=f"run {run}")
    return session.run(program)


def explore(
    runs: Sequence[Sequence[str]],
    seed: int = 0,
    feature_names: Sequence[str] = ("h_bar",),
    workers: int = 1,
    progress: Progress = SILENT,
    config: RigConfig | None = None,
) -> TransitionSet:
    """Record each run of a schedule on a fresh rig from rest; run ids are run positions.

    With workers > 1 the runs go to parallel processes (joblib): each has its own rig and seed,
    so the result is the same; progress then counts runs, else revolutions.
    """
    if workers <= 1 or len(runs) <= 1:
        progress.start("explore", sum(len(actions) for actions in runs))
        recorded = [explore_run(a, seed, run, progress, config) for run, a in enumerate(runs)]
    else:
        progress.start("explore", len(runs))
        jobs = (delayed(explore_run)(a, seed, run, config=config) for run, a in enumerate(runs))
        recorded = []
        for revolutions in Parallel(n_jobs=workers, return_as="generator")(jobs):
            recorded.append(revolutions)
            progress.advance()
    return transitions_from_revolutions(recorded, feature_names)


@dataclass(frozen=True)
class Evaluation:
    """A policy run from rest: per-revolution H̄ (NaN where invalid), action, cost, and frames."""

    h_bars: np.ndarray
    actions: np.ndarray
    costs: np.ndarray
    frame_h: np.ndarray
    frame_targets: np.ndarray

    def summary(self, alpha: float) -> EvaluationSummary:
        """H̄, C̄ and R̄ = H̄ − α·C̄ over the valid revolutions."""
        valid = np.isfinite(self.h_bars)
        return summarize(self.h_bars[valid], self.costs[valid], alpha)


Controller = Policy | Sequence[str]


def evaluate(
    controller: Controller,
    revolutions: int = EVALUATION_REVOLUTIONS,
    seed: int = 0,
    keep_frames: int = 0,
    progress: Progress = SILENT,
    config: RigConfig | None = None,
) -> Evaluation:
    """Run a policy (or a schedule, cycled) from rest; keep the first `keep_frames` frames.

    progress: advanced once per revolution (the caller starts the phase).
    """
    if revolutions < 1:
        raise ValueError("revolutions must be at least 1")
    session = counting_revolutions(sim_session(seed=seed, config=config), progress)
    if isinstance(controller, Sequence):
        cycled = [controller[i % len(controller)] for i in range(revolutions)]
        program = ScheduleProgram(cycled, label="schedule", mode=Mode.EVALUATION)
    else:
        program = PolicyProgram(controller, revolutions=revolutions, mode=Mode.EVALUATION)
    done = session.run(program)
    frames = session.recording.frames[:keep_frames]
    return Evaluation(
        h_bars=np.array([r.features.h_bar if r.features.valid else math.nan for r in done]),
        actions=np.array([1 if r.action == "a1" else 0 for r in done]),
        costs=np.array([r.cost for r in done]),
        frame_h=np.array(
            [math.nan if f.detection.h_px is None else f.detection.h_px for f in frames]
        ),
        frame_targets=np.array([f.targets for f in frames]).reshape(-1, 2),
    )


def evaluate_many(
    controllers: Sequence[Controller],
    revolutions: int = EVALUATION_REVOLUTIONS,
    seed: int = 0,
    workers: int = 2,
    keep_frames: int = 0,
    progress: Progress = SILENT,
    phase: str = "evaluate",
    config: RigConfig | None = None,
    on_result: Callable[[list[int], Evaluation], None] | None = None,
) -> list[Evaluation]:
    """Evaluations in parallel processes (joblib), each on a fresh rig with the same seed.

    Common random numbers: every controller meets the same disturbances and sensor noise, so
    differences between them are the controllers' own, and equal policies score equally — so
    equal controllers (the same θ fitted for two α, say) are run once. progress: a phase of one
    step per distinct controller. on_result: called as each distinct controller's evaluation
    arrives (in order), with the positions in `controllers` that it is the evaluation of.
    """
    distinct: list[Controller] = []
    for controller in controllers:
        if controller not in distinct:
            distinct.append(controller)
    progress.start(phase, len(distinct))
    rig_seed = run_seed(seed, EVALUATION_RUN)
    jobs = [
        delayed(evaluate)(c, revolutions, rig_seed, keep_frames, config=config) for c in distinct
    ]
    results = []
    for result in Parallel(n_jobs=workers, return_as="generator")(jobs):
        done = distinct[len(results)]
        results.append(result)
        progress.advance()
        if on_result is not None:
            on_result([i for i, c in enumerate(controllers) if c == done], result)
    return [results[distinct.index(c)] for c in controllers]

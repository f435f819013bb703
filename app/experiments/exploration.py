"""A study cell's exploration: runs from rest on fresh rigs of its seed, each as long as one run
of the paper's probing schedule, played by one of three schemes — so every scheme gets the same
revolutions, and only what it does with them differs.

- probing: the paper's a1^k a0^k a1^k a0^10, k = 1…k_max (section 4).
- random: a1 with probability 0.5 each revolution, a0 else (the paper's biased baseline, unbiased).
- optimistic: app.control.exploration's program, which drives the rig to the state–action pairs
  its own model of the cell's states (features, grounding, N_s) has the fewest samples of.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator

import numpy as np

from app.control.exploration import OptimisticExplorer
from app.control.schedules import probing_run, random_schedule
from app.experiments.runs import EVALUATION_RUN, explore_run, run_seed
from app.experiments.study_grid import Config, Exploration
from app.learning.transitions import TransitionSet
from app.vision.features import feature_columns

RANDOM_P_A1 = 0.5
# The schemes' own random numbers come from seeds apart from every rig's (run_seed < 10⁶), so a
# scheme's choices never share a stream with the rig's disturbances.
SCHEME_SEED_OFFSET = 10**9


def exploration_runs(config: Config, seed: int, k_max: int) -> Iterator[list]:
    """The revolutions of each exploration run of the cell, run after run (rig seeds
    run_seed(seed, run), the evaluation's left out), under `config.exploration`."""
    probing = probing_run(range(1, k_max + 1))
    explorer = OptimisticExplorer(
        feature_columns(config.features),
        config.n_states,
        config.grounding,
        SCHEME_SEED_OFFSET + seed,
    )
    for run in itertools.count():
        if run == EVALUATION_RUN:
            continue
        yield explore_run(_program(config.exploration, probing, explorer, seed, run), seed, run)


def _program(
    exploration: Exploration,
    probing: list[str],
    explorer: OptimisticExplorer,
    seed: int,
    run: int,
):
    if exploration == "probing":
        return probing
    if exploration == "random":
        return random_schedule(len(probing), RANDOM_P_A1, SCHEME_SEED_OFFSET + run_seed(seed, run))
    return explorer.run(len(probing), label=f"run {run}")


def exploration_summary(transitions: TransitionSet) -> dict[str, float]:
    """What the exploration itself cost the rig: its mean H̄ and C̄ over the usable revolutions
    (the robot time it spent low, and the effort)."""
    usable = transitions.usable()
    return {
        "explored_h_bar": float(np.mean(transitions.features[usable, 0])),
        "explored_c_bar": float(np.mean(transitions.cost[usable])),
    }

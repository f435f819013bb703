"""A toy stochastic model of H̄ per revolution, for testing and benchmarking the learning code."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from app.learning.transitions import A1, TransitionSet

REST_H_BAR_PX = 3.0
HIGH_ORBIT_H_BAR_PX = 28.0


def paper_like_transitions(
    actions_by_run: Sequence[Sequence[int] | Sequence[str]],
    random_state: int | np.random.Generator = 0,
    a1_cost: float = 5.0,
) -> TransitionSet:
    """Simulate runs from rest under given action sequences (each of 0 = a0, 1 = a1, or of the
    names "a0" / "a1" as a schedule of `app.control.schedules` gives them).

    a1 pulls H̄ 40 % of the way toward the high orbit (28 px) with noise of 1 px, or 3 px below
    15 px where the ball moves chaotically; a0 lets it decay 8 % of the way toward rest (3 px)
    with 0.7 px noise. H̄ stays within [0, 40] px. Each a1 revolution costs `a1_cost` notches.
    """
    rng = np.random.default_rng(random_state)
    runs = []
    for actions in actions_by_run:
        actions = _indices(actions)
        h_bar = np.empty(actions.size + 1)
        h_bar[0] = REST_H_BAR_PX
        noise = rng.standard_normal(actions.size)
        for i, action in enumerate(actions):
            h = h_bar[i]
            if action == A1:
                h_next = h + 0.4 * (HIGH_ORBIT_H_BAR_PX - h) + (3.0 if h < 15.0 else 1.0) * noise[i]
            else:
                h_next = h - 0.08 * (h - REST_H_BAR_PX) + 0.7 * noise[i]
            h_bar[i + 1] = min(max(h_next, 0.0), 40.0)
        runs.append((h_bar, actions, a1_cost * (actions == A1)))
    return TransitionSet.from_runs(runs)


def _indices(actions: Sequence[int] | Sequence[str]) -> np.ndarray:
    values = np.asarray(actions)
    if values.dtype.kind in "US":
        return np.array([("a0", "a1").index(name) for name in values], dtype=int)
    return values.astype(int)

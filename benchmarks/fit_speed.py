"""Timings of the learning code: the paper-sized fit, policy iteration on 1,000 states, 10⁶ fits."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
from results import record  # a sibling script: run as python benchmarks/fit_speed.py

from app.control.schedules import probing_run
from app.learning.fit import fit_model
from app.learning.solver import solve_average_reward
from app.learning.synthetic import paper_like_transitions


def best_of(repeats: int, task: Callable[[], object]) -> float:
    """The fastest of `repeats` runs of task, in seconds."""
    timings = []
    for _ in range(repeats):
        started = time.perf_counter()
        task()
        timings.append(time.perf_counter() - started)
    return min(timings)


def banded_mdp(n_states: int, random_state: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A grounded-like MDP: a0 drifts down, a1 up, each to ≤ 5 neighbouring states."""
    rng = np.random.default_rng(random_state)
    transition = np.zeros((2, n_states, n_states))
    for action, drift in ((0, -2), (1, 2)):
        for s in range(n_states):
            targets = np.clip(s + drift + np.arange(-2, 3), 0, n_states - 1)
            np.add.at(transition[action, s], targets, rng.random(5))
    transition /= transition.sum(axis=2, keepdims=True)
    h_bar = np.linspace(3.0, 28.0, n_states)
    return transition, np.column_stack([h_bar, h_bar - 5.0])


def main() -> dict[str, float]:
    paper = paper_like_transitions([probing_run(range(1, 11))[:252]] * 2, random_state=0)
    paper_s = best_of(5, lambda: fit_model(paper, 1.0))
    print(f"fit, {len(paper)} transitions, N_s=10, 5 seeds: {paper_s:.3f} s (≤ 0.2 s)")

    transition, reward = banded_mdp(1000)
    available = np.ones((1000, 2), dtype=bool)
    solution = solve_average_reward(transition, reward, available, initial_state=0)
    solve_s = best_of(3, lambda: solve_average_reward(transition, reward, available, 0))
    print(
        f"policy iteration, 1000 states, 2 actions: {solve_s:.3f} s (≤ 1 s), "
        f"{solution.iterations} iterations"
    )

    runs = [np.random.default_rng(run).integers(0, 2, 100_000) for run in range(10)]
    large = paper_like_transitions(runs, random_state=1)
    # Each k-means restart costs ~0.6 s on 10⁶ points, so the large fit makes one per seed.
    large_s = best_of(1, lambda: fit_model(large, 1.0))
    print(f"fit, {len(large):,} transitions, N_s=10, 5 seeds: {large_s:.2f} s (≤ 10 s)")
    return {
        "paper_fit_transitions": len(paper),
        "paper_fit_s": paper_s,
        "policy_iteration_1000_states_s": solve_s,
        "large_fit_transitions": len(large),
        "large_fit_s": large_s,
    }


if __name__ == "__main__":
    record("fit_speed", main())

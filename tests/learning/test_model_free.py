"""Model-free learners on small problems whose optimal average reward is known."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from app.learning.model_free import (
    Decay,
    DifferentialQLearning,
    DifferentialSarsa,
    TileCodedQLearning,
    TileCoder,
)
from app.learning.solver import solve_average_reward


def random_unichain_mdp(seed: int, n_states: int = 4):
    """Every action reaches every state, so each policy's gain is the same from any start."""
    rng = np.random.default_rng(seed)
    transition = rng.dirichlet(np.ones(n_states) * 0.5, size=(2, n_states)) + 1e-3
    transition /= transition.sum(axis=2, keepdims=True)
    reward = rng.normal(0.0, 1.0, (n_states, 2))
    return transition, reward


def policy_gain(transition, reward, policy) -> float:
    """Exact gain of a stationary policy of a unichain MDP (stationary distribution · r)."""
    rows = np.arange(len(policy))
    p = transition[policy, rows]
    n = p.shape[0]
    a = np.vstack([p.T - np.eye(n), np.ones(n)])
    pi = np.linalg.lstsq(a, np.r_[np.zeros(n), 1.0], rcond=None)[0]
    return float(pi @ reward[rows, policy])


def learn_tabular(agent, transition, reward, steps: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    state = 0
    action = agent.act(state)
    for _ in range(steps):
        next_state = int(rng.choice(transition.shape[2], p=transition[action, state]))
        next_action = agent.act(next_state)
        agent.update(state, action, reward[state, action], next_state, next_action)
        state, action = next_state, next_action


@pytest.mark.slow
@pytest.mark.parametrize("learner", [DifferentialQLearning, DifferentialSarsa])
def test_tabular_learners_find_the_optimal_average_reward(learner):
    """Over 8 random MDPs: the greedy policy is within 5 % (of the spread between the best and
    worst policy) of the optimal gain, exactly optimal on most, and R̄ near the optimal gain."""
    exact = 0
    for seed in range(8):
        transition, reward = random_unichain_mdp(seed)
        optimal = solve_average_reward(transition, reward, np.ones((4, 2), dtype=bool), 0)
        gains = [
            policy_gain(transition, reward, np.array(p))
            for p in itertools.product([0, 1], repeat=4)
        ]
        spread = max(gains) - min(gains)
        agent = learner(n_states=4, random_state=seed, epsilon=Decay(0.2, 5000, floor=0.02))
        learn_tabular(agent, transition, reward, 40_000, seed)
        learned = policy_gain(transition, reward, agent.greedy())
        assert optimal.gain - learned <= 0.05 * spread, seed
        assert abs(agent.average_reward - optimal.gain) < abs(agent.average_reward - min(gains))
        exact += bool(np.array_equal(agent.greedy(), optimal.policy))
    assert exact >= 6


def test_sarsa_needs_the_next_action():
    agent = DifferentialSarsa(n_states=2)
    with pytest.raises(ValueError, match="next action"):
        agent.update(0, 1, 1.0, 1)


def test_tiles_partition_the_box_and_neighbours_share_tiles():
    coder = TileCoder(low=(0.0, -1.0), high=(1.0, 1.0), tiles_per_dim=4, n_tilings=8)
    near, same, far = coder.active([0.5, 0.0]), coder.active([0.52, 0.01]), coder.active([0.9, 0.9])
    assert near.shape == (8,) and np.all((near >= 0) & (near < coder.n_features))
    # One tile per tiling, each tiling in its own index range.
    assert np.array_equal(near // coder.tiles_per_tiling, np.arange(8))
    assert np.intersect1d(near, same).size >= 6 > np.intersect1d(near, far).size
    assert np.array_equal(coder.active([5.0, 5.0]), coder.active([1.0, 1.0]))  # clipped


COST = 0.5


def orbit_step(x: float, action: int, noise: float) -> tuple[float, float]:
    """A 1-D stand-in for H̄: a1 pulls x a quarter of the way to 1, a0 lets it decay by 5 %."""
    nxt = x + 0.25 * (1.0 - x) if action else 0.95 * x
    nxt = min(1.0, max(0.0, nxt + noise))
    return nxt, nxt - COST * action


def average_reward(rule, noises: np.ndarray) -> float:
    x, total = 0.0, 0.0
    for noise in noises:
        x, r = orbit_step(x, rule(x), noise)
        total += r
    return total / noises.size


@pytest.mark.slow
def test_tile_coded_q_learning_matches_the_best_threshold_on_a_continuous_orbit():
    rng = np.random.default_rng(0)
    agent = TileCodedQLearning(
        coder=TileCoder(low=(0.0,), high=(1.0,), tiles_per_dim=10, n_tilings=8),
        step_size=Decay(0.5, 20_000, floor=0.02),
        epsilon=Decay(0.3, 10_000, floor=0.02),
        random_state=1,
    )
    x = 0.0
    for noise in rng.normal(0.0, 0.03, 60_000):
        action = agent.act(np.array([x]))
        nxt, reward = orbit_step(x, action, noise)
        agent.update(np.array([x]), action, reward, np.array([nxt]))
        x = nxt
    test_noise = np.random.default_rng(7).normal(0.0, 0.03, 20_000)
    best = max(
        average_reward(lambda x, t=t: int(x < t), test_noise) for t in np.linspace(0, 1.01, 41)
    )
    learned = average_reward(lambda x: agent.greedy_action(np.array([x])), test_noise)
    always_a1 = average_reward(lambda x: 1, test_noise)
    assert best > always_a1 + 0.05  # a threshold pays here, so there is something to learn
    assert learned >= best - 0.02 * abs(best)

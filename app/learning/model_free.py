"""Model-free learners for the average-reward problem, to compare with the paper's model-based one.

The paper maximises the long-run average of H̄ − α·C, so these are the average-reward
("differential") forms of Sutton & Barto (2nd ed., section 10.3) rather than discounted ones:
each keeps an estimate R̄ of the average reward and learns action values relative to it.
- `DifferentialQLearning` and `DifferentialSarsa`: tabular, on grounded states.
- `TileCodedQLearning`: linear Q on tile-coded continuous features (section 9.5.4).
All explore ε-greedily with a decaying ε and a decaying step size, and are pure NumPy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Decay:
    """A schedule start / (1 + t / half_life), floored at `floor`: start / 2 at t = half_life;
    it sums to infinity with a square-summable tail, as stochastic approximation needs."""

    start: float
    half_life: float
    floor: float = 0.0

    def __post_init__(self) -> None:
        if self.start < 0 or self.half_life <= 0 or self.floor < 0:
            raise ValueError(f"need start, floor >= 0 and half_life > 0, got {self}")

    def at(self, t: int) -> float:
        return max(self.floor, self.start / (1.0 + t / self.half_life))


@dataclass(kw_only=True)
class _EpsilonGreedy:
    """The shared machinery: ε-greedy choice with random tie-breaking, the step counter, R̄.

    step_size: β_t of the values; epsilon: ε_t; average_step: η, R̄ moves by η·β_t·δ.
    """

    n_actions: int = 2
    step_size: Decay = Decay(0.5, 20_000, floor=0.01)
    epsilon: Decay = Decay(0.2, 20_000, floor=0.01)
    average_step: float = 0.1
    random_state: int | np.random.Generator = 0
    average_reward: float = field(default=0.0, init=False)
    steps: int = field(default=0, init=False)
    rng: np.random.Generator = field(init=False)

    def __post_init__(self) -> None:
        if self.n_actions < 1:
            raise ValueError(f"n_actions must be at least 1, got {self.n_actions}")
        if not 0 < self.average_step <= 1:
            raise ValueError(f"average_step must lie in (0, 1], got {self.average_step}")
        self.rng = np.random.default_rng(self.random_state)

    def _choose(self, values: np.ndarray) -> int:
        if self.rng.random() < self.epsilon.at(self.steps):
            return int(self.rng.integers(self.n_actions))
        return _argmax(values, self.rng)

    def _learn(self, error: float) -> float:
        """Advance the step counter and R̄ by one TD error δ; return this step's step size."""
        step = self.step_size.at(self.steps)
        self.average_reward += self.average_step * step * error
        self.steps += 1
        return step


@dataclass(kw_only=True)
class DifferentialQLearning(_EpsilonGreedy):
    """Tabular average-reward Q-learning: Q(s, a) += β·δ with
    δ = r − R̄ + maxₐ′ Q(s′, a′) − Q(s, a), and R̄ += η·β·δ."""

    n_states: int
    q: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.n_states < 1:
            raise ValueError(f"n_states must be at least 1, got {self.n_states}")
        self.q = np.zeros((self.n_states, self.n_actions))

    def act(self, state: int) -> int:
        return self._choose(self.q[state])

    def greedy(self) -> np.ndarray:
        """(S,) the greedy action of each state (ties to the lower action)."""
        return np.argmax(self.q, axis=1)

    def _target(self, next_state: int, next_action: int | None) -> float:
        return float(self.q[next_state].max())

    def update(
        self,
        state: int,
        action: int,
        reward: float,
        next_state: int,
        next_action: int | None = None,
    ) -> None:
        """Learn from one transition; SARSA also needs the action taken in `next_state`."""
        error = reward - self.average_reward + self._target(next_state, next_action)
        error -= self.q[state, action]
        self.q[state, action] += self._learn(error) * error


@dataclass(kw_only=True)
class DifferentialSarsa(DifferentialQLearning):
    """Tabular average-reward SARSA: the target uses Q(s′, a′) of the action actually chosen."""

    def _target(self, next_state: int, next_action: int | None) -> float:
        if next_action is None:
            raise ValueError("SARSA needs the next action")
        return float(self.q[next_state, next_action])


@dataclass(frozen=True)
class TileCoder:
    """`n_tilings` uniform grids over the box [low, high] (d dims), each offset by a fraction of
    a tile along every dimension (the asymmetric offsets 1, 3, 5, … of Sutton & Barto 9.5.4).

    A point activates one tile per tiling; `n_features` counts all tiles of all tilings.
    """

    low: tuple[float, ...]
    high: tuple[float, ...]
    tiles_per_dim: int = 8
    n_tilings: int = 8

    def __post_init__(self) -> None:
        low, high = np.asarray(self.low, float), np.asarray(self.high, float)
        if low.ndim != 1 or low.shape != high.shape or low.size == 0:
            raise ValueError(f"low and high must be equal-length vectors, got {low}, {high}")
        if not np.all(high > low):
            raise ValueError("high must exceed low in every dimension")
        if self.tiles_per_dim < 1 or self.n_tilings < 1:
            raise ValueError("tiles_per_dim and n_tilings must be at least 1")

    @property
    def n_dims(self) -> int:
        return len(self.low)

    @property
    def tiles_per_tiling(self) -> int:
        # One extra tile per dimension: the offsets shift the grids past `high`.
        return (self.tiles_per_dim + 1) ** self.n_dims

    @property
    def n_features(self) -> int:
        return self.n_tilings * self.tiles_per_tiling

    def active(self, point: np.ndarray) -> np.ndarray:
        """(n_tilings,) indices of the tiles containing `point` (clipped into the box)."""
        low, high = np.asarray(self.low), np.asarray(self.high)
        x = (np.clip(np.asarray(point, float), low, high) - low) / (high - low)
        offsets = np.arange(self.n_tilings)[:, None] * (2 * np.arange(self.n_dims) + 1)
        shifted = x * self.tiles_per_dim + (offsets % self.n_tilings) / self.n_tilings
        cells = np.minimum(shifted.astype(int), self.tiles_per_dim)
        width = self.tiles_per_dim + 1
        flat = (cells * width ** np.arange(self.n_dims)).sum(axis=1)
        return np.arange(self.n_tilings) * self.tiles_per_tiling + flat


@dataclass(kw_only=True)
class TileCodedQLearning(_EpsilonGreedy):
    """Differential semi-gradient Q-learning with Q(x, a) = Σ w[a, tiles(x)] (Sutton & Barto
    10.3 with the tile coder of 9.5.4). The step size is per tiling: β / n_tilings per weight."""

    coder: TileCoder
    weights: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        super().__post_init__()
        self.weights = np.zeros((self.n_actions, self.coder.n_features))

    def values(self, point: np.ndarray) -> np.ndarray:
        """(A,) Q(x, ·) at a feature vector."""
        return self.weights[:, self.coder.active(point)].sum(axis=1)

    def act(self, point: np.ndarray) -> int:
        return self._choose(self.values(point))

    def greedy_action(self, point: np.ndarray) -> int:
        return _argmax(self.values(point), None)

    def update(self, point: np.ndarray, action: int, reward: float, next_point: np.ndarray) -> None:
        tiles = self.coder.active(point)
        error = reward - self.average_reward + float(self.values(next_point).max())
        error -= float(self.weights[action, tiles].sum())
        step = self._learn(error)
        self.weights[action, tiles] += step / self.coder.n_tilings * error


def _argmax(values: np.ndarray, rng: np.random.Generator | None) -> int:
    """The best action; ties broken at random (or to the lowest index without a generator)."""
    best = np.flatnonzero(values >= values.max() - 1e-12 * max(1.0, math.fabs(values.max())))
    return int(best[0] if rng is None or best.size == 1 else rng.choice(best))

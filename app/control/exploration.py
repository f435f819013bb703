"""Adaptive exploration on the control loop: a program that goes where its own model of the
states has the fewest samples (app.learning.exploration), refitted as the data grows.

One `OptimisticExplorer` keeps what was seen across the runs of one exploration (each run from
rest on a fresh rig or after a reset); `explorer.run(n)` is the program of one run.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from app.control.programs import ACTION_NAMES, SAFE_ACTION, Mode
from app.learning.errors import FitInputError
from app.learning.exploration import optimistic_action, optimistic_values
from app.learning.grounding import Grounding, GroundingMethod, ground
from app.vision.features import RevolutionFeatures

# Revolutions between two groundings of the states (k-means on every start so far); in between,
# each new transition is counted in the current states.
REFIT_REVOLUTIONS = 25
GROUNDING_N_INIT = 3


@dataclass
class OptimisticExplorer:
    """The transitions seen so far, grounded in `n_states` states of `features` (columns, H̄
    first) by `method`, and counted; until there are enough to ground, actions are a1 or a0 at
    random. Each decision takes the action of the highest optimistic value in the current state.
    """

    features: tuple[str, ...]
    n_states: int
    method: GroundingMethod = "kmeans"
    seed: int = 0
    refit_revolutions: int = REFIT_REVOLUTIONS
    start: list[tuple[float, ...]] = field(default_factory=list, init=False)
    action: list[int] = field(default_factory=list, init=False)
    successor: list[tuple[float, ...]] = field(default_factory=list, init=False)
    grounding: Grounding | None = field(default=None, init=False)
    counts: np.ndarray | None = field(default=None, init=False)
    _values: np.ndarray | None = field(default=None, init=False)
    _grounded_at: int = field(default=0, init=False)
    _rng: np.random.Generator = field(init=False)

    def __post_init__(self) -> None:
        if self.features[:1] != ("h_bar",):
            raise ValueError(f"features must start with h_bar, got {self.features}")
        if self.n_states < 1 or self.refit_revolutions < 1:
            raise ValueError("n_states and refit_revolutions must be at least 1")
        self._rng = np.random.default_rng(self.seed)

    def run(self, revolutions: int, label: str = "optimistic exploration") -> ExplorationRun:
        """The program of one run of `revolutions` revolutions, adding to what was seen."""
        return ExplorationRun(self, revolutions, label)

    def record(self, start: RevolutionFeatures, action: int, successor: RevolutionFeatures) -> None:
        """One transition; regrounds every `refit_revolutions`, else counts it in the states."""
        self.start.append(start.vector(self.features))
        self.action.append(action)
        self.successor.append(successor.vector(self.features))
        if self.grounding is None or len(self.action) - self._grounded_at >= self.refit_revolutions:
            self._reground()
        elif self.counts is not None:
            s, s_next = self.grounding.assign(np.array([self.start[-1], self.successor[-1]]))
            self.counts[action, s, s_next] += 1
            self._values = optimistic_values(self.counts)

    def decide(self, last: RevolutionFeatures) -> int:
        """The action index after a revolution with these (valid) features."""
        if self.grounding is None or self._values is None:
            return int(self._rng.integers(len(ACTION_NAMES)))
        state = int(self.grounding.assign(np.array([last.vector(self.features)]))[0])
        return optimistic_action(self._values[state], self._rng)

    def _reground(self) -> None:
        if len(self.action) < self.refit_revolutions:
            return
        start = np.array(self.start)
        exact = self.features.index("prev_action") if "prev_action" in self.features else None
        try:
            grounding = ground(
                start, self.n_states, self.method, self.seed, GROUNDING_N_INIT, exact
            )
        except FitInputError:  # too few distinct states yet: keep the states there are
            return
        labels = grounding.assign(np.concatenate([start, np.array(self.successor)]))
        n = len(self.action)
        flat = (np.array(self.action) * self.n_states + labels[:n]) * self.n_states + labels[n:]
        counts = np.bincount(flat, minlength=len(ACTION_NAMES) * self.n_states**2)
        self.grounding, self._grounded_at = grounding, n
        self.counts = counts.reshape(len(ACTION_NAMES), self.n_states, self.n_states)
        self._values = optimistic_values(self.counts)


@dataclass
class ExplorationRun:
    """One run of an `OptimisticExplorer` (a Program): each revolution's transition is recorded,
    then the explorer chooses; a revolution without valid features gets the safe hold and
    records nothing."""

    explorer: OptimisticExplorer
    revolutions: int
    label: str = "optimistic exploration"
    mode: Mode = Mode.EXPLORATION
    _decided: int = field(default=0, init=False)
    _previous: tuple[RevolutionFeatures, int] | None = field(default=None, init=False)

    @property
    def planned_revolutions(self) -> int:
        return self.revolutions

    def next_action(self, last: RevolutionFeatures) -> str | None:
        if self._previous is not None and self._previous[0].valid and last.valid:
            self.explorer.record(self._previous[0], self._previous[1], last)
        if self._decided >= self.revolutions:
            return None
        self._decided += 1
        action = self.explorer.decide(last) if last.valid else ACTION_NAMES.index(SAFE_ACTION)
        self._previous = (last, action)
        return ACTION_NAMES[action]

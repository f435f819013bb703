"""The database of transitions (H̄ᵢ₋₁, aᵢ, H̄ᵢ), recorded one revolution at a time (paper, §3)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.learning.errors import FitInputError

A0 = 0
A1 = 1
# a0 and a1: a learner always knows both actions; one absent from its data is unavailable.
N_ACTIONS = max(A0, A1) + 1


@dataclass(frozen=True, eq=False)
class TransitionSet:
    """n recorded revolutions; row i is one transition.

    start: (n, d) features at the start of revolution i (column 0 is H̄ in px, then any extras).
    action: (n,) int action index applied during the revolution (0 = a0, 1 = a1, ...).
    features: (n, d) features measured over the revolution, i.e. the successor state. In recorded
        data `features[i] == start[i + 1]` within a run; each row carries its own successor, so
        run boundaries and invalid revolutions are never stitched across.
    cost: (n,) control cost measured over the revolution, in servo notches.
    run: (n,) int run id; index: (n,) int revolution number within the run.
    valid: (n,) bool, False where the revolution's features could not be measured.
    """

    start: np.ndarray
    action: np.ndarray
    features: np.ndarray
    cost: np.ndarray
    run: np.ndarray
    index: np.ndarray
    valid: np.ndarray

    def __post_init__(self) -> None:
        start = as_feature_rows(self.start)
        features = as_feature_rows(self.features)
        if start.ndim != 2 or start.shape[1] == 0:
            raise ValueError(f"start must have shape (n, d) with d >= 1, got {start.shape}")
        if features.shape != start.shape:
            raise ValueError(f"features shape {features.shape} != start shape {start.shape}")
        n = start.shape[0]
        columns = {}
        for name, dtype in (("action", int), ("cost", float), ("run", int), ("index", int)):
            value = np.asarray(getattr(self, name))
            if value.shape != (n,):
                raise ValueError(f"{name} must have shape ({n},), got {value.shape}")
            if dtype is int and value.size and not np.array_equal(value, np.round(value)):
                raise ValueError(f"{name} must hold integers")
            columns[name] = value.astype(dtype)
        valid = np.asarray(self.valid)
        if valid.shape != (n,) or valid.dtype != bool:
            raise ValueError(f"valid must be a bool array of shape ({n},), got {valid.shape}")
        if np.any(columns["action"] < 0):
            raise ValueError("action indices must be >= 0")
        usable = valid
        for name, array in (("start", start), ("features", features)):
            if not np.all(np.isfinite(array[usable])):
                raise ValueError(f"{name} has non-finite values in valid rows")
        for name, array in (("start", start), ("features", features), ("valid", valid)):
            array.setflags(write=False)
            object.__setattr__(self, name, array)
        for name, array in columns.items():
            array.setflags(write=False)
            object.__setattr__(self, name, array)

    def __len__(self) -> int:
        return self.start.shape[0]

    @property
    def n_features(self) -> int:
        """d, the number of features per state (H̄ first)."""
        return self.start.shape[1]

    def usable(self) -> np.ndarray:
        """(n,) bool mask of the transitions a model may learn from (valid, finite cost)."""
        return self.valid & np.isfinite(self.cost)

    def usable_to_fit(self) -> np.ndarray:
        """`usable()`, refusing a fit when no transition is (FitInputError on "transitions")."""
        usable = self.usable()
        if not usable.any():
            raise FitInputError("transitions", "no usable transitions to fit")
        return usable

    @classmethod
    def from_runs(cls, runs: list[tuple[np.ndarray, np.ndarray, np.ndarray]]) -> TransitionSet:
        """Build from runs of `(features (m + 1, d) or (m + 1,), action (m,), cost (m,))`.

        Row 0 of a run's features is the state before its first revolution (the ball at rest);
        all revolutions are marked valid.
        """
        if not runs:
            raise ValueError("no runs given")
        parts = []
        for run_id, (run_features, action, cost) in enumerate(runs):
            run_features = as_feature_rows(run_features)
            m = len(action)
            if run_features.shape[0] != m + 1:
                raise ValueError(
                    f"run {run_id}: {run_features.shape[0]} feature rows for {m} actions, "
                    f"expected {m + 1}"
                )
            parts.append((run_features[:-1], action, run_features[1:], cost, run_id, m))
        return cls(
            start=np.concatenate([p[0] for p in parts]),
            action=np.concatenate([np.asarray(p[1], dtype=int) for p in parts]),
            features=np.concatenate([p[2] for p in parts]),
            cost=np.concatenate([np.asarray(p[3], dtype=float) for p in parts]),
            run=np.concatenate([np.full(p[5], p[4]) for p in parts]),
            index=np.concatenate([np.arange(p[5]) for p in parts]),
            valid=np.ones(sum(p[5] for p in parts), dtype=bool),
        )


def as_feature_rows(values: np.ndarray) -> np.ndarray:
    """Features as a float (n, d) array; a 1-D array is n samples of H̄ alone."""
    array = np.asarray(values, dtype=float)
    return array[:, None] if array.ndim == 1 else array

"""Grounding discrete MDP states in feature space: k-means of start states or a uniform H̄ grid."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from sklearn.cluster import KMeans
from sklearn.metrics import pairwise_distances_argmin
from threadpoolctl import ThreadpoolController

from app.learning.errors import FitInputError
from app.learning.transitions import as_feature_rows

GroundingMethod = Literal["kmeans", "uniform"]
# Below this many samples k-means runs on one OpenMP thread: threads gain nothing there, and on a
# busy machine their spin-waits made a 500-sample fit 20x slower.
SINGLE_THREAD_MAX_SAMPLES = 100_000
# Finding the loaded thread pools costs ~3 ms, more than a small fit: do it once.
THREADPOOLS = ThreadpoolController()


@dataclass(frozen=True, eq=False)
class Grounding:
    """N_s states, each the region of feature space nearest to its centre.

    centers: (N_s, k) sorted by H̄ (column 0, px). k-means grounds on all d features (k = d); the
        uniform grid grounds on H̄ alone (k = 1, centres are the grid cells' midpoints).
    method: "kmeans" or "uniform". seed: the k-means random_state (None for the grid).
    """

    centers: np.ndarray
    method: GroundingMethod
    seed: int | None = None

    def __post_init__(self) -> None:
        centers = np.asarray(self.centers, dtype=float)
        if centers.ndim != 2 or centers.shape[0] == 0 or centers.shape[1] == 0:
            raise ValueError(
                f"centers must have shape (N_s, k) with N_s, k >= 1, got {centers.shape}"
            )
        if not np.all(np.isfinite(centers)):
            raise ValueError("centers must be finite")
        if np.any(np.diff(centers[:, 0]) < 0):
            raise ValueError("centers must be sorted by H̄ (column 0)")
        centers.setflags(write=False)
        object.__setattr__(self, "centers", centers)

    @property
    def n_states(self) -> int:
        return self.centers.shape[0]

    def assign(self, features: np.ndarray) -> np.ndarray:
        """(n,) int labels: the nearest centre to each row of `features` (n, d ≥ k).

        A 1-D array is n values of H̄. Only the first k columns are compared with the centres.
        """
        rows = as_feature_rows(features)
        k = self.centers.shape[1]
        if rows.ndim != 2 or rows.shape[1] < k:
            raise ValueError(f"features must have shape (n, >= {k}), got {rows.shape}")
        if k == 1:
            centers = self.centers[:, 0]
            return np.searchsorted((centers[1:] + centers[:-1]) / 2.0, rows[:, 0], side="left")
        return pairwise_distances_argmin(rows[:, :k], self.centers)


def ground(
    start: np.ndarray,
    n_states: int = 10,
    method: GroundingMethod = "kmeans",
    seed: int = 0,
    n_init: int = 10,
) -> Grounding:
    """Ground n_states states in the start features `start` (n, d), H̄ in column 0.

    "kmeans" clusters the rows (sklearn Lloyd k-means, `random_state=seed`, `n_init` restarts);
    "uniform" splits [min H̄, max H̄] into n_states equal cells. Raises ValueError when n_states
    exceeds the number of distinct start states.
    """
    if method not in ("kmeans", "uniform"):
        raise FitInputError("method", f"method must be 'kmeans' or 'uniform', got {method!r}")
    start = as_feature_rows(start)
    if start.ndim != 2 or start.shape[0] == 0:
        raise ValueError(f"start must have shape (n, d) with n >= 1, got {start.shape}")
    if not np.all(np.isfinite(start)):
        raise ValueError("start features must be finite")
    if n_states < 1:
        raise FitInputError("n_states", f"n_states must be >= 1, got {n_states}")
    columns = start if method == "kmeans" else start[:, :1]
    n_distinct = _count_distinct(columns, n_states)
    if n_states > n_distinct:
        raise FitInputError(
            "n_states",
            f"cannot ground {n_states} states in {n_distinct} distinct start states; "
            "lower n_states or record more transitions",
        )
    if method == "kmeans":
        if n_init < 1:
            raise ValueError(f"n_init must be >= 1, got {n_init}")
        kmeans = KMeans(n_states, n_init=n_init, random_state=seed, algorithm="lloyd")
        threads = 1 if start.shape[0] <= SINGLE_THREAD_MAX_SAMPLES else None
        with THREADPOOLS.limit(limits=threads, user_api="openmp"):
            centers = kmeans.fit(start).cluster_centers_
        return Grounding(centers[np.argsort(centers[:, 0], kind="stable")], "kmeans", seed)
    edges = np.linspace(columns.min(), columns.max(), n_states + 1)
    return Grounding(((edges[1:] + edges[:-1]) / 2.0)[:, None], "uniform")


def _count_distinct(rows: np.ndarray, enough: int) -> int:
    """The number of distinct rows, or any count >= `enough` once that many are certain."""
    distinct_h_bar = np.unique(rows[: 10 * enough, 0]).size
    if distinct_h_bar >= enough:
        return distinct_h_bar
    return np.unique(rows, axis=0).shape[0]

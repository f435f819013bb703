"""Grounding discrete MDP states in feature space: k-means of standardised start states, a
uniform H̄ grid, or k-means times the previous action (the product grounding).

The server imports this module for `Grounding` (a stored model's states, a table policy's
lookup), never to ground: scikit-learn, which only `ground` needs, is imported there, so the
server does not carry it (≈ 70 MB of its resident memory; tests/api/test_server_imports.py).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cache
from typing import Any, Literal

import numpy as np
from ckmeans import ckmeans
from threadpoolctl import ThreadpoolController

from app.learning.errors import FitInputError
from app.learning.transitions import as_feature_rows

GroundingMethod = Literal["kmeans", "uniform", "product"]
GROUNDING_METHODS: tuple[GroundingMethod, ...] = ("kmeans", "uniform", "product")
# Below this many samples k-means runs on one OpenMP thread: threads gain nothing there, and on a
# busy machine their spin-waits made a 500-sample fit 20x slower.
SINGLE_THREAD_MAX_SAMPLES = 100_000
# Nearest centres are found this many (point, centre, column) differences at a time.
NEAREST_CHUNK_VALUES = 1 << 20


@dataclass(frozen=True, eq=False)
class Grounding:
    """N_s states, each the region of feature space nearest to its centre.

    centers: (N_s, k) in feature units, sorted by H̄ (column 0, px). k-means grounds on all d
        features (k = d); the uniform grid on H̄ alone (k = 1, the grid cells' midpoints).
    method: "kmeans", "uniform" or "product". seed: the k-means random_state asked for (None for
        the grid); k-means in one dimension is exact and the same for every seed (`ground`).
    mean, scale: (k,) the standardisation distances are measured in, (x − mean) / scale (the
        StandardScaler fitted to the start states); None measures in feature units.
    exact_column: a discrete column (the product grounding's prev_action) that a state must match
        before distance counts; a value no state has is matched by distance over every column.
    """

    centers: np.ndarray
    method: GroundingMethod
    seed: int | None = None
    mean: np.ndarray | None = None
    scale: np.ndarray | None = None
    exact_column: int | None = None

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
        k = centers.shape[1]
        if (self.mean is None) != (self.scale is None):
            raise ValueError("give both mean and scale of the standardisation, or neither")
        if self.mean is not None:
            for name in ("mean", "scale"):
                value = np.asarray(getattr(self, name), dtype=float)
                if value.shape != (k,) or not np.all(np.isfinite(value)):
                    raise ValueError(f"{name} must be finite with shape ({k},)")
                value.setflags(write=False)
                object.__setattr__(self, name, value)
            if np.any(self.scale <= 0):
                raise ValueError("scale must be > 0")
        if self.exact_column is not None and not 0 < self.exact_column < k:
            raise ValueError(f"exact_column must lie in [1, {k}), got {self.exact_column}")
        centers.setflags(write=False)
        object.__setattr__(self, "centers", centers)

    @property
    def n_states(self) -> int:
        return self.centers.shape[0]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: centres, method, seed, the scaler (mean, scale) and the exact column."""
        return {
            "centers": self.centers.tolist(),
            "method": self.method,
            "seed": self.seed,
            "mean": None if self.mean is None else self.mean.tolist(),
            "scale": None if self.scale is None else self.scale.tolist(),
            "exact_column": self.exact_column,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Grounding:
        """Also reads groundings stored before the scaler (no "mean": feature units)."""
        return cls(
            np.asarray(data["centers"], dtype=float),
            data["method"],
            data.get("seed"),
            data.get("mean"),
            data.get("scale"),
            data.get("exact_column"),
        )

    def subset(self, states: np.ndarray) -> Grounding:
        """The grounding restricted to some of its states (a bool mask or indices, in order)."""
        return replace(self, centers=self.centers[states])

    def assign(self, features: np.ndarray) -> np.ndarray:
        """(n,) int labels: the nearest centre to each row of `features` (n, d ≥ k).

        A 1-D array is n values of H̄. Only the first k columns are compared with the centres.
        """
        rows = as_feature_rows(features)
        k = self.centers.shape[1]
        if rows.ndim != 2 or rows.shape[1] < k:
            raise ValueError(f"features must have shape (n, >= {k}), got {rows.shape}")
        rows = rows[:, :k]
        if k == 1:  # nearest in 1-D is the same in any units
            centers = self.centers[:, 0]
            return np.searchsorted((centers[1:] + centers[:-1]) / 2.0, rows[:, 0], side="left")
        points, centers = self._standardised(rows), self._standardised(self.centers)
        column = self.exact_column
        labels = _nearest(points, centers)
        if column is None:
            return labels
        others = np.arange(k) != column
        for value in np.unique(self.centers[:, column]):
            rows_of, states_of = rows[:, column] == value, self.centers[:, column] == value
            if rows_of.any():
                nearest = _nearest(points[rows_of][:, others], centers[states_of][:, others])
                labels[rows_of] = np.flatnonzero(states_of)[nearest]
        return labels

    def _standardised(self, rows: np.ndarray) -> np.ndarray:
        return rows if self.mean is None else (rows - self.mean) / self.scale


def ground(
    start: np.ndarray,
    n_states: int = 10,
    method: GroundingMethod = "kmeans",
    seed: int = 0,
    n_init: int = 10,
    exact_column: int | None = None,
) -> Grounding:
    """Ground n_states states in the start features `start` (n, d), H̄ in column 0.

    "kmeans" clusters the standardised rows (sklearn StandardScaler, then k-means); "uniform"
    splits [min H̄, max H̄] into n_states equal cells; "product" clusters the other columns into
    n_states / m states by k-means and pairs each with every one of the m values of the discrete
    `exact_column` (prev_action).

    k-means minimises the within-cluster sum of squared distances. In more than one dimension
    that is NP-hard, and Lloyd's algorithm (`random_state=seed`, the best of `n_init` restarts)
    finds a local minimum that depends on the seed. In one dimension (H̄ alone, or the product
    grounding's H̄ beside prev_action) clusters are intervals and dynamic programming finds
    the global minimum exactly (Ckmeans.1d.dp: Wang & Song, R Journal 3(2), 2011), the optimum
    the restarts approximate: no restarts, and the same states for every seed.
    Raises ValueError when n_states exceeds the number of distinct start states.
    """
    if method not in GROUNDING_METHODS:
        raise FitInputError(
            "method", f"method must be one of {', '.join(GROUNDING_METHODS)}, got {method!r}"
        )
    start = as_feature_rows(start)
    if start.ndim != 2 or start.shape[0] == 0:
        raise ValueError(f"start must have shape (n, d) with n >= 1, got {start.shape}")
    if not np.all(np.isfinite(start)):
        raise ValueError("start features must be finite")
    if n_states < 1:
        raise FitInputError("n_states", f"n_states must be >= 1, got {n_states}")
    if method == "uniform":
        _check_distinct(start[:, :1], n_states)
        edges = np.linspace(start[:, 0].min(), start[:, 0].max(), n_states + 1)
        return Grounding(((edges[1:] + edges[:-1]) / 2.0)[:, None], "uniform")
    if n_init < 1:
        raise ValueError(f"n_init must be >= 1, got {n_init}")
    from sklearn.preprocessing import StandardScaler  # only here: see the module's docstring

    scaler = StandardScaler().fit(start)
    scaled = scaler.transform(start)
    if method == "kmeans":
        _check_distinct(start, n_states)
        centers = scaler.inverse_transform(_kmeans(scaled, n_states, seed, n_init))
        return Grounding(_by_h_bar(centers), "kmeans", seed, scaler.mean_, scaler.scale_)
    if exact_column is None or not 0 < exact_column < start.shape[1]:
        raise FitInputError(
            "features", "the product grounding needs prev_action among the features, after H̄"
        )
    values = np.unique(start[:, exact_column])
    if n_states % values.size:
        raise FitInputError(
            "n_states",
            f"n_states must be a multiple of the {values.size} values of prev_action for the "
            f"product grounding, got {n_states}",
        )
    others = np.arange(start.shape[1]) != exact_column
    _check_distinct(start[:, others], n_states // values.size)
    clusters = _kmeans(scaled[:, others], n_states // values.size, seed, n_init)
    centers = np.empty((n_states, start.shape[1]))
    centers[:, others] = np.repeat(
        clusters * scaler.scale_[others] + scaler.mean_[others], values.size, axis=0
    )
    centers[:, exact_column] = np.tile(values, clusters.shape[0])
    return Grounding(_by_h_bar(centers), "product", seed, scaler.mean_, scaler.scale_, exact_column)


def is_exact(method: GroundingMethod, features: tuple[str, ...]) -> bool:
    """Whether `ground` finds the same states for every seed: the uniform grid, and k-means in
    one dimension (H̄ alone; H̄ beside prev_action for the product grounding)."""
    clustered = [name for name in features if not (method == "product" and name == "prev_action")]
    return method == "uniform" or len(clustered) == 1


def _kmeans(scaled: np.ndarray, n_clusters: int, seed: int, n_init: int) -> np.ndarray:
    """(n_clusters, d) centres of k-means on the rows `scaled` (n, d): exact in one dimension,
    else the best of `n_init` Lloyd runs from k-means++ seeds drawn with `seed`."""
    if scaled.shape[1] == 1:
        return np.array([[cluster.mean()] for cluster in ckmeans(scaled[:, 0], n_clusters)])
    from sklearn.cluster import KMeans  # only here: see the module's docstring

    kmeans = KMeans(n_clusters, n_init=n_init, random_state=seed, algorithm="lloyd")
    threads = 1 if scaled.shape[0] <= SINGLE_THREAD_MAX_SAMPLES else None
    with _threadpools().limit(limits=threads, user_api="openmp"):
        return kmeans.fit(scaled).cluster_centers_


@cache
def _threadpools() -> ThreadpoolController:
    """The loaded thread pools, found once: that costs ~3 ms, more than a small fit."""
    return ThreadpoolController()


def _nearest(points: np.ndarray, centers: np.ndarray) -> np.ndarray:
    """(n,) index of the Euclidean-nearest of `centers` (m, k) to each row of `points` (n, k),
    the first on a tie; computed in chunks so that no (n, m, k) array is held at once."""
    labels = np.empty(points.shape[0], dtype=np.intp)
    step = max(1, NEAREST_CHUNK_VALUES // centers.size)
    for first in range(0, points.shape[0], step):
        chunk = points[first : first + step]
        distances = ((chunk[:, None, :] - centers[None, :, :]) ** 2).sum(axis=2)
        labels[first : first + step] = distances.argmin(axis=1)
    return labels


def _by_h_bar(centers: np.ndarray) -> np.ndarray:
    return centers[np.argsort(centers[:, 0], kind="stable")]


def _check_distinct(rows: np.ndarray, n_states: int) -> None:
    n_distinct = _count_distinct(rows, n_states)
    if n_states > n_distinct:
        raise FitInputError(
            "n_states",
            f"cannot ground {n_states} states in {n_distinct} distinct start states; "
            "lower n_states or record more transitions",
        )


def _count_distinct(rows: np.ndarray, enough: int) -> int:
    """The number of distinct rows, or any count >= `enough` once that many are certain."""
    distinct_h_bar = np.unique(rows[: 10 * enough, 0]).size
    if distinct_h_bar >= enough:
        return distinct_h_bar
    return np.unique(rows, axis=0).shape[0]

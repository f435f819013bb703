"""A fitted seed's states and actions over a grid of two feature columns: the regions a plot of
one feature against another colours by the action the policy takes there."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.learning.fit import SeedModel

# Columns that only take whole values (action indices).
DISCRETE_COLUMNS = frozenset({"prev_action"})


@dataclass(frozen=True, eq=False)
class Regions:
    """x (nx,), y (ny,): the grid cells' centres; states, actions (ny, nx): the grounded state
    and the policy's action index of each cell; reads: the columns the policy reads; held: the
    value each of those besides x and y is held at."""

    x: np.ndarray
    y: np.ndarray
    states: np.ndarray
    actions: np.ndarray
    reads: tuple[str, ...]
    held: dict[str, float]


def policy_regions(
    model: SeedModel,
    features: tuple[str, ...],
    x_column: str,
    y_column: str,
    x_range: tuple[float, float],
    y_range: tuple[float, float],
    nx: int,
    ny: int,
) -> Regions:
    """Classify an nx × ny grid over [x_range] × [y_range] with the seed's own state table.

    features: the model's feature columns (H̄ first). The policy reads the grounding's first k of
    them; a column it reads that is neither x nor y is held at the scaler's mean (the mean start
    state), or the centres' mean without a scaler; prev_action, an action index, at its mean
    rounded (the more common previous action). A column the policy does not read leaves the
    regions unchanged along it.
    """
    if nx < 1 or ny < 1:
        raise ValueError(f"the grid needs nx, ny >= 1, got {nx} × {ny}")
    grounding = model.grounding
    read = tuple(features[: grounding.centers.shape[1]])
    x = _cell_centres(x_range, nx)
    y = _cell_centres(y_range, ny)
    centre = grounding.centers.mean(axis=0) if grounding.mean is None else grounding.mean
    grid_x, grid_y = np.meshgrid(x, y)
    columns, held = [], {}
    for index, name in enumerate(read):
        if name == x_column:
            columns.append(grid_x.ravel())
        elif name == y_column:
            columns.append(grid_y.ravel())
        else:
            value = float(round(centre[index]) if name in DISCRETE_COLUMNS else centre[index])
            held[name] = value
            columns.append(np.full(grid_x.size, value))
    rows = np.column_stack(columns)
    states = grounding.assign(rows).reshape(ny, nx)
    actions = model.table_policy(read).decide_rows(rows).reshape(ny, nx)
    return Regions(x, y, states, actions, read, held)


def _cell_centres(bounds: tuple[float, float], n: int) -> np.ndarray:
    low, high = bounds
    if not (np.isfinite(low) and np.isfinite(high) and low < high):
        raise ValueError(f"a range must be finite with low < high, got {bounds}")
    with np.errstate(over="ignore", invalid="ignore"):
        edges = np.linspace(low, high, n + 1)
        centres = (edges[1:] + edges[:-1]) / 2.0
    if not np.isfinite(centres).all():
        raise ValueError(f"a range of {n} cells from {low} to {high} overflows")
    return centres

"""A stored model's policy regions: one seed's states and actions over a grid of two feature
columns (app.learning.regions), with the actions by name, for the plot of y against x."""

from __future__ import annotations

from dataclasses import dataclass

from sqlalchemy.orm import Session

from app.control.programs import ACTION_NAMES
from app.learning.fit import SeedModel
from app.learning.regions import policy_regions
from app.service import catalog
from app.service.errors import Invalid


@dataclass(frozen=True)
class PolicyRegions:
    """x, y: the cells' centres; states, actions: [y][x] each cell's grounded state and the
    action its seed's table takes; reads: the columns the policy reads; held: the value of each
    of those besides x and y."""

    seed: int | None
    x: list[float]
    y: list[float]
    states: list[list[int]]
    actions: list[list[str]]
    reads: list[str]
    held: dict[str, float]


def model_regions(
    session: Session,
    model_id: int,
    *,
    x: str,
    y: str,
    x_min: float,
    x_max: float,
    y_min: float,
    y_max: float,
    nx: int,
    ny: int,
    seed_index: int,
) -> PolicyRegions:
    """The regions of the model's seed `seed_index` over [x_min, x_max] × [y_min, y_max] in
    nx × ny cells; NotFound, or Invalid naming `seed_index` for no such seed or one with no
    action anywhere."""
    model = catalog.model(session, model_id)
    seeds = model.seed_models
    if seed_index >= len(seeds):
        raise Invalid("seed_index", f"model {model_id} has {len(seeds)} seeds")
    seed = SeedModel.from_dict(seeds[seed_index])
    if not (seed.solution.policy >= 0).any():
        message = f"seed {seed.seed} of model {model_id} has no state with an action, so no regions"
        raise Invalid("seed_index", message)
    regions = policy_regions(
        seed, tuple(model.features), x, y, (x_min, x_max), (y_min, y_max), nx, ny
    )
    return PolicyRegions(
        seed=seed.seed,
        x=regions.x.tolist(),
        y=regions.y.tolist(),
        states=regions.states.tolist(),
        actions=[[ACTION_NAMES[a] for a in cells] for cells in regions.actions.tolist()],
        reads=list(regions.reads),
        held=regions.held,
    )

"""What the database holds, as the service hands it out: frozen plain objects read from the rows
inside their session, so that no ORM row (nor its lazy loads) leaves the service."""

from __future__ import annotations

from dataclasses import dataclass, fields
from datetime import datetime
from typing import Any, TypeVar

from app.storage.models import Base, FrameRow, ModelRow, PolicyRow, TransitionRow, VideoRow

T = TypeVar("T")


def _columns(cls: type[T], row: Base) -> T:
    """The dataclass of the row's columns of the same names."""
    return cls(**{field.name: getattr(row, field.name) for field in fields(cls)})


@dataclass(frozen=True)
class StoredTransition:
    """One revolution of a run: the H̄ it started from, its action and cost, the H̄ it ended at,
    and the start and end feature vectors (the run's `feature_names`)."""

    index: int
    start_h_bar: float | None
    action: str
    h_bar: float | None
    cost: float
    valid: bool
    start_features: list[float | None]
    features: list[float | None]

    @classmethod
    def of(cls, row: TransitionRow) -> StoredTransition:
        return _columns(cls, row)


@dataclass(frozen=True)
class StoredFrame:
    """One camera frame of a run: H, the centroids (px) when found, the joint targets (notches)."""

    index: int
    t: float
    h: float | None
    ball: tuple[float, float] | None
    patch: tuple[float, float] | None
    ok: bool
    targets: tuple[int, int]
    revolution: int
    video_pts: int | None  # its image in the run's video (StoredVideo); None when not in it

    @classmethod
    def of(cls, row: FrameRow) -> StoredFrame:
        return cls(
            index=row.index,
            t=row.t,
            h=row.h,
            ball=None if row.ball_x is None else (row.ball_x, row.ball_y),
            patch=None if row.patch_x is None else (row.patch_x, row.patch_y),
            ok=row.ok,
            targets=(row.target_1, row.target_2),
            revolution=row.revolution,
            video_pts=row.video_pts,
        )


@dataclass(frozen=True)
class StoredVideo:
    """A run's video: frame row k is at its `video_pts` · `frame_period_s` in it; the first
    `lead_in_frames` are the revolutions before the first transition."""

    status: str
    codec: str
    frame_period_s: float
    lead_in_frames: int
    frames: int
    dropped_frames: int
    width_px: int | None
    height_px: int | None
    bytes: int
    reason: str | None

    @classmethod
    def of(cls, row: VideoRow) -> StoredVideo:
        return _columns(cls, row)


@dataclass(frozen=True)
class StoredPolicy:
    """A policy of a rig: its kind and parameters, the model it runs (if any), whether it is its
    rig's active policy."""

    id: int
    rig: str
    kind: str
    params: dict[str, Any]
    model_id: int | None
    active: bool
    created_at: datetime
    label: str

    @classmethod
    def of(cls, row: PolicyRow) -> StoredPolicy:
        return _columns(cls, row)


@dataclass(frozen=True)
class StoredModel:
    """A fitted model: what it was fitted on and with, θ and R̂, and each seed's model as
    `SeedModel.to_dict` stored it (its gain and θ may be ∞)."""

    id: int
    created_at: datetime
    run_ids: list[int]
    rigs: list[str]
    provenance: dict[str, Any] | None
    alpha: float
    n_states: int
    method: str
    features: list[str]
    seeds: list[int]
    theta: float | None
    theta_is_infinite: bool
    r_hat: float | None
    transitions_used: int
    seed_models: list[dict[str, Any]]

    @classmethod
    def of(cls, row: ModelRow) -> StoredModel:
        return cls(
            id=row.id,
            created_at=row.created_at,
            run_ids=row.run_ids,
            rigs=row.rigs,
            provenance=row.provenance,
            alpha=row.alpha,
            n_states=row.n_states,
            method=row.method,
            features=row.fit.get("features", ["h_bar"]),  # fits from before features: H̄ only
            seeds=row.seeds,
            theta=row.theta,
            theta_is_infinite=row.fit["theta"] == "inf",
            r_hat=row.r_hat,
            transitions_used=row.transitions_used,
            seed_models=row.fit["seed_models"],
        )


@dataclass(frozen=True)
class Lease:
    """Which server drives a rig: where it runs, since when, its last heartbeat, and whether the
    lease is live by the database's clock."""

    host: str
    pid: int
    since: datetime
    renewed_at: datetime
    expires_at: datetime
    live: bool


@dataclass(frozen=True)
class RigListing:
    """A rig with data in this database: its runs, its lease; `this_server`: this server's."""

    name: str
    this_server: bool
    runs: int
    lease: Lease | None

"""Tables: runs, their frames, transitions (and those as columns, for fits) and videos, fitted
models, policies, rig settings and leases, the paper's experiments run by a server.

Runs, policies and settings belong to a rig (its name), so that several servers can share one
database; a lease says which server drives a rig now.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from datetime import UTC, datetime
from typing import TYPE_CHECKING, Any, ClassVar

from sqlalchemy import (
    JSON,
    BigInteger,
    Boolean,
    DateTime,
    Float,
    ForeignKey,
    Integer,
    LargeBinary,
    String,
)
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, relationship

from app.learning.jsonable import finite_or_none
from app.vision.features import FEATURE_NAMES

if TYPE_CHECKING:
    from app.learning.fit import FittedModel


def utc_now() -> datetime:
    return datetime.now(UTC)


def as_utc(value: datetime) -> datetime:
    """The instant in UTC: every time stored is UTC (SQLite hands it back naive, and keeps no
    offset given to it, so a time with another offset must be converted before it is stored)."""
    return value.astimezone(UTC) if value.tzinfo is not None else value.replace(tzinfo=UTC)


RIG_NAME_LENGTH = 64
DEFAULT_RIG = "sim"  # the simulated rig's name, as in a rig file without `name`


class Base(DeclarativeBase):
    type_annotation_map: ClassVar[dict] = {dict[str, Any]: JSON, list[Any]: JSON}


class Run(Base):
    """One program on the rig: an exploration schedule, an evaluation or a control run."""

    __tablename__ = "runs"

    id: Mapped[int] = mapped_column(primary_key=True)
    rig: Mapped[str] = mapped_column(String(RIG_NAME_LENGTH), index=True, default=DEFAULT_RIG)
    kind: Mapped[str] = mapped_column(String(16))
    status: Mapped[str] = mapped_column(String(16), index=True)
    schedule: Mapped[str | None] = mapped_column(String(16))
    params: Mapped[dict[str, Any]]
    policy_id: Mapped[int | None] = mapped_column(ForeignKey("policies.id"))
    alpha: Mapped[float | None]
    started_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utc_now)
    ended_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True))
    revolutions_done: Mapped[int] = mapped_column(default=0)
    revolutions_planned: Mapped[int | None]
    reason: Mapped[str | None] = mapped_column(String(200))
    # The columns of its transitions' feature vectors, so a fit can pick any it recorded.
    feature_names: Mapped[list[Any]] = mapped_column(default=lambda: list(FEATURE_NAMES))
    # H̄ of each revolution held before the first transition to bring the ball to rest.
    settle_h_bars: Mapped[list[Any]] = mapped_column(default=list)
    # What produced it: rig file, thresholds, loop, actions, simulator, code (storage.provenance).
    provenance: Mapped[dict[str, Any] | None]
    # Its camera's frames, when they were kept (loaded with the run: every listing shows it).
    video: Mapped[VideoRow | None] = relationship(viewonly=True, lazy="selectin")


class FrameRow(Base):
    """One tick of a run: the detection and the targets commanded."""

    __tablename__ = "frames"

    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id"), primary_key=True)
    index: Mapped[int] = mapped_column(Integer, primary_key=True)
    revolution: Mapped[int]
    t: Mapped[float] = mapped_column(Float)
    h: Mapped[float | None]
    ball_x: Mapped[float | None]
    ball_y: Mapped[float | None]
    patch_x: Mapped[float | None]
    patch_y: Mapped[float | None]
    ok: Mapped[bool] = mapped_column(Boolean)
    target_1: Mapped[int]
    target_2: Mapped[int]
    # Where its image is in the run's video (videos): its pts in loop periods; None when the
    # frame is not in it (video off, or dropped by an encoder that fell behind).
    video_pts: Mapped[int | None]


class VideoRow(Base):
    """A run's video: the file, what it holds, and how its frames line up with the run's rows.

    A frame row's image is the video's frame at the row's `video_pts`. The video begins with
    `lead_in_frames` frames before the first row: the revolutions that led to the first
    transition's start (the settle holds, or the revolution before), so that every transition can
    be seen again. A re-visioned run shares its source's file (`path`).
    """

    __tablename__ = "videos"

    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id"), primary_key=True)
    path: Mapped[str] = mapped_column(String(255), index=True)  # in the video directory
    # recording (video_files.BEING_WRITTEN), complete, empty, failed or interrupted
    status: Mapped[str] = mapped_column(String(16))
    codec: Mapped[str] = mapped_column(String(32))
    frame_period_s: Mapped[float]
    lead_in_frames: Mapped[int] = mapped_column(default=0)
    frames: Mapped[int] = mapped_column(default=0)
    dropped_frames: Mapped[int] = mapped_column(default=0)
    width_px: Mapped[int | None]
    height_px: Mapped[int | None]
    bytes: Mapped[int] = mapped_column(BigInteger, default=0)  # a long run's passes 2 GiB
    reason: Mapped[str | None] = mapped_column(String(200))


class TransitionRow(Base):
    """One revolution of a run: start features, action, features after, cost."""

    __tablename__ = "transitions"

    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id"), primary_key=True)
    index: Mapped[int] = mapped_column(Integer, primary_key=True)
    action: Mapped[str] = mapped_column(String(8))
    cost: Mapped[float]
    start_h_bar: Mapped[float | None]
    h_bar: Mapped[float | None]
    start_features: Mapped[list[Any]]
    features: Mapped[list[Any]]
    valid: Mapped[bool] = mapped_column(Boolean)


class TransitionBlock(Base):
    """A run's transitions with indices in [first_index, first_index + BLOCK_TRANSITIONS), one
    little-endian array per column, as a fit reads them (app.storage.transition_blocks). Derived
    from the rows, which stay the record: `count` says how many rows it was made from."""

    __tablename__ = "transition_blocks"

    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id"), primary_key=True)
    first_index: Mapped[int] = mapped_column(Integer, primary_key=True)
    count: Mapped[int]
    n_features: Mapped[int]  # d: the run's feature columns (Run.feature_names)
    index: Mapped[bytes] = mapped_column(LargeBinary)  # int64 (count,)
    action: Mapped[bytes] = mapped_column(LargeBinary)  # int8 (count,): app.control ACTION_NAMES
    cost: Mapped[bytes] = mapped_column(LargeBinary)  # float64 (count,)
    valid: Mapped[bytes] = mapped_column(LargeBinary)  # bool (count,)
    # float64 (d, count): the vectors column after column (a column at a time for a fit); NaN
    # where the row has None
    start_features: Mapped[bytes] = mapped_column(LargeBinary)
    features: Mapped[bytes] = mapped_column(LargeBinary)


class ModelRow(Base):
    """A fitted model: its inputs (runs, α, N_s, method, seeds) and the full fit for audit."""

    __tablename__ = "models"

    id: Mapped[int] = mapped_column(primary_key=True)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utc_now)
    run_ids: Mapped[list[Any]]
    rigs: Mapped[list[Any]]  # the rigs of those runs: a model may pool several rigs' data
    alpha: Mapped[float]
    n_states: Mapped[int]
    method: Mapped[str] = mapped_column(String(16))
    seeds: Mapped[list[Any]]
    transitions_used: Mapped[int]
    theta: Mapped[float | None]
    r_hat: Mapped[float | None]
    fit: Mapped[dict[str, Any]]
    # The code and the exact inputs of the fit (its transitions' digest).
    provenance: Mapped[dict[str, Any] | None]

    @classmethod
    def of_fit(
        cls,
        fitted: FittedModel,
        inputs: Mapping[str, Any],
        run_ids: Sequence[int],
        rigs: Sequence[str],
        provenance: dict[str, Any],
    ) -> ModelRow:
        """The row of a fit of the request `inputs` (alpha, n_states, method, seeds) on the runs'
        transitions (none named for an experiment's own exploration)."""
        return cls(
            run_ids=list(run_ids),
            rigs=list(rigs),
            alpha=inputs["alpha"],
            n_states=inputs["n_states"],
            method=inputs["method"],
            seeds=list(inputs["seeds"]),
            transitions_used=fitted.n_transitions,
            theta=finite_or_none(fitted.theta),
            r_hat=finite_or_none(fitted.r_hat),
            fit=fitted.to_dict(),
            provenance=provenance,
        )


class PolicyRow(Base):
    """A decision rule the rig can run: from a model, a threshold on H̄, or a constant action."""

    __tablename__ = "policies"

    id: Mapped[int] = mapped_column(primary_key=True)
    rig: Mapped[str] = mapped_column(String(RIG_NAME_LENGTH), index=True, default=DEFAULT_RIG)
    kind: Mapped[str] = mapped_column(String(16))
    params: Mapped[dict[str, Any]]
    model_id: Mapped[int | None] = mapped_column(ForeignKey("models.id"))
    model: Mapped[ModelRow | None] = relationship()
    active: Mapped[bool] = mapped_column(Boolean, default=False)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utc_now)
    label: Mapped[str] = mapped_column(String(200))


class ExperimentRow(Base):
    """The paper's experiment run by a server (app.service.experiments): its request, its stage
    and progress, and what it found so far in results.json's shape (`gyre reproduce`), kept so
    that it outlives the page that started it and, failed, the server that ran it."""

    __tablename__ = "experiments"

    id: Mapped[int] = mapped_column(primary_key=True)
    rig: Mapped[str] = mapped_column(String(RIG_NAME_LENGTH), index=True, default=DEFAULT_RIG)
    status: Mapped[str] = mapped_column(String(16), index=True)  # running, done, failed
    size: Mapped[str] = mapped_column(String(16))  # quick or paper: the ReproduceSettings
    seed: Mapped[int]
    settings: Mapped[dict[str, Any]]
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utc_now)
    ended_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True))
    # The stage it is in, its steps done of all, and every stage begun: {name, total, started_s}.
    stage: Mapped[str] = mapped_column(String(32), default="queued")
    done: Mapped[int] = mapped_column(default=0)
    total: Mapped[int] = mapped_column(default=0)
    stages: Mapped[list[Any]] = mapped_column(default=list)
    results: Mapped[dict[str, Any]] = mapped_column(default=dict)
    # Per α of ALPHAS, the stored model and the policy made of it (null until fitted).
    model_ids: Mapped[list[Any]] = mapped_column(default=list)
    policy_ids: Mapped[list[Any]] = mapped_column(default=list)
    error: Mapped[str | None] = mapped_column(String(500))
    # The code and the rig file the experiment simulated.
    provenance: Mapped[dict[str, Any] | None]


class RigSetting(Base):
    """A rig setting saved from the API (the vision thresholds); overrides the rig file's."""

    __tablename__ = "rig_settings"

    rig: Mapped[str] = mapped_column(String(RIG_NAME_LENGTH), primary_key=True)
    key: Mapped[str] = mapped_column(String(64), primary_key=True)
    value: Mapped[dict[str, Any]]


class RigLease(Base):
    """Which server drives a rig: renewed by its heartbeat, taken over only once expired."""

    __tablename__ = "rig_leases"

    rig: Mapped[str] = mapped_column(String(RIG_NAME_LENGTH), primary_key=True)
    holder: Mapped[str] = mapped_column(String(64))
    host: Mapped[str] = mapped_column(String(255))
    pid: Mapped[int]
    since: Mapped[datetime] = mapped_column(DateTime(timezone=True))
    renewed_at: Mapped[datetime] = mapped_column(DateTime(timezone=True))
    expires_at: Mapped[datetime] = mapped_column(DateTime(timezone=True))


class ImportedDataset(Base):
    """A dataset imported into this database (app.storage.datasets): importing it again is
    refused, naming the runs it became."""

    __tablename__ = "imported_datasets"

    id: Mapped[str] = mapped_column(String(64), primary_key=True)  # the manifest's dataset_id
    imported_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utc_now)
    run_ids: Mapped[list[Any]]

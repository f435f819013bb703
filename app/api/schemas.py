"""Request and response bodies of the API (docs/api.md is the contract)."""

from __future__ import annotations

from dataclasses import asdict
from datetime import UTC, datetime
from pathlib import Path
from typing import Annotated, Any, Literal, get_type_hints

from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationInfo,
    computed_field,
    create_model,
    field_validator,
    model_validator,
)

from app.control.loop import LoopStats
from app.control.programs import ACTION_NAMES
from app.control.schedules import MAX_REVOLUTIONS
from app.learning.fit import MAX_SEEDS, MAX_STATE_SEEDS, MAX_STATES
from app.learning.jsonable import finite_or_none
from app.service.fit_jobs import FitJob, FitJobStatus
from app.service.rig_status import RigStatus
from app.service.run_state import RunState
from app.service.stored import StoredModel, StoredPolicy
from app.storage.records import MAX_ID, ActionName, FeatureColumn, RunKind, RunStatus
from app.vision.detect import Detection
from app.vision.features import FEATURE_NAMES
from app.vision.thresholds import VisionThresholds


def _as_utc(value: datetime) -> datetime:
    """SQLite hands back naive datetimes; everything stored is UTC."""
    return value if value.tzinfo is not None else value.replace(tzinfo=UTC)


UtcDatetime = Annotated[datetime, AfterValidator(_as_utc)]


def _integral_float(value: Any) -> Any:
    """7.0 is the integer 7 (as in JSON Schema); 7.5, "7" and true stay wrong."""
    return int(value) if isinstance(value, float) and value.is_integer() else value


# After an int's constraints (so that they stay JSON Schema's minimum and maximum): a request
# body's integer is strict (no bools, no strings), but 7.0 counts as 7.
INTEGRAL_FLOAT = BeforeValidator(_integral_float)
Int = Annotated[int, INTEGRAL_FLOAT]
Id = Annotated[int, Field(ge=1, le=MAX_ID), INTEGRAL_FLOAT]
# Seeds of NumPy's generators and scikit-learn's random_state: 32-bit unsigned.
Seed = Annotated[int, Field(ge=0, le=2**32 - 1), INTEGRAL_FLOAT]
# α beyond this makes every cost dominate H̄ by more than float precision can tell apart.
MAX_ALPHA = 1e6
Alpha = Annotated[float, Field(ge=0, le=MAX_ALPHA, allow_inf_nan=False)]
MAX_FIT_RUNS = 100


class VideoOut(BaseModel):
    """A run's video (GET /api/runs/{id}/video): frame row k is at `video_pts`·`frame_period_s`
    in it; the first `lead_in_frames` are the revolutions before the first transition."""

    model_config = ConfigDict(from_attributes=True)

    status: Literal["recording", "complete", "empty", "failed", "interrupted"]
    codec: str
    frame_period_s: float
    lead_in_frames: int
    frames: int
    dropped_frames: int
    width_px: int | None
    height_px: int | None
    bytes: int
    reason: str | None


class RunOut(BaseModel):
    id: int
    rig: str
    kind: RunKind
    status: RunStatus
    schedule: str | None
    params: dict[str, Any]
    policy_id: int | None
    alpha: float | None
    started_at: UtcDatetime
    ended_at: UtcDatetime | None
    revolutions_done: int
    revolutions_planned: int | None
    reason: str | None = None
    # The columns of its transitions' start_features / features vectors.
    feature_names: list[str] = Field(default_factory=lambda: list(FEATURE_NAMES))
    h_bar: float | None = None
    c_bar: float | None = None
    r_bar: float | None = None
    # What produced the run (app.storage.provenance); None for runs recorded before it existed.
    provenance: dict[str, Any] | None = None
    # H̄ of the revolutions held before the first transition so that the run begins at rest
    # (explorations and evaluations; docs/safety.md): never among its transitions.
    settle_h_bars: list[float | None] = Field(default_factory=list)
    # Its camera's frames as video, when kept (GYRE_VIDEO); None in GET /api/rig's run (memory).
    video: VideoOut | None = None

    @computed_field
    @property
    def settling(self) -> bool:
        """Still holding for the ball to come to rest: no transition recorded yet."""
        return self.status == "running" and self.kind != "control" and self.revolutions_done == 0

    @classmethod
    def of(cls, run: RunState) -> RunOut:
        """The run on the rig, as the service keeps it."""
        return cls.model_validate(run, from_attributes=True)


# The loop's own LoopStats, field for field, and the recorder's and the video's health beside them.
LoopStatsOut = create_model(
    "LoopStatsOut",
    **{name: (kind, ...) for name, kind in get_type_hints(LoopStats).items()},
    recorder_backlog=(int, ...),
    recorder_failures=(int, ...),
    # The spill file holding records the database rejected (docs/safety.md), once there is one.
    recorder_spill=(Path | None, ...),
    # Camera frames the video encoder had to drop, being too far behind (never waited for), and
    # frames waiting for it; None with no video (GYRE_VIDEO=off).
    video_dropped_frames=(int | None, ...),
    video_backlog_frames=(int | None, ...),
)


class DetectionOut(BaseModel):
    ball: tuple[float, float] | None
    patch: tuple[float, float] | None
    h: float | None
    ok: bool
    reason: str | None

    @classmethod
    def of(cls, detection: Detection) -> DetectionOut:
        d = detection
        return cls(ball=d.ball_px, patch=d.patch_px, h=d.h_px, ok=d.ok, reason=d.reason)


class CameraOut(BaseModel):
    """The camera driver's health: how old its newest frame is, how many frames went unread."""

    frame_age_s: float | None
    dropped_frames: int | None


class RigOut(BaseModel):
    mode: Literal["idle", "exploration", "control", "evaluation", "estop"]
    run_id: int | None
    run: RunOut | None
    active_policy_id: int | None
    estop_reason: str | None
    faults: list[str]
    stats: LoopStatsOut
    last_detection: DetectionOut | None
    camera: CameraOut
    rig: str
    rig_name: str
    sim_speed: float

    @classmethod
    def of(cls, status: RigStatus) -> RigOut:
        run, detection = status.run, status.last_detection
        return cls(
            mode=status.mode,
            run_id=None if run is None else run.id,
            run=None if run is None else RunOut.of(run),
            active_policy_id=status.active_policy_id,
            estop_reason=status.estop_reason,
            faults=list(status.faults),
            stats=LoopStatsOut(
                **asdict(status.stats),
                recorder_backlog=status.recorder_backlog,
                recorder_failures=status.recorder_failures,
                recorder_spill=status.recorder_spill,
                video_dropped_frames=status.video_dropped_frames,
                video_backlog_frames=status.video_backlog_frames,
            ),
            last_detection=None if detection is None else DetectionOut.of(detection),
            camera=CameraOut(
                frame_age_s=finite_or_none(status.frame_age_s),
                dropped_frames=status.dropped_frames,
            ),
            rig=status.rig,
            rig_name=status.rig_name,
            sim_speed=status.sim_speed,
        )


class LeaseOut(BaseModel):
    """Which server drives a rig: where it runs, since when, and its last heartbeat."""

    host: str
    pid: int
    since: UtcDatetime
    renewed_at: UtcDatetime
    expires_at: UtcDatetime
    live: bool


class RigListingOut(BaseModel):
    """A rig with data in this database; `this_server`: the one this server drives."""

    name: str
    this_server: bool
    runs: int
    lease: LeaseOut | None


class StrictIn(BaseModel):
    """A request body: a bool is not a number and a numeric string is not a number either."""

    model_config = ConfigDict(strict=True)


class PaperExploration(StrictIn):
    schedule: Literal["paper"]
    # At most the paper's six runs: 6 runs of k = 1..100 are 96 900 revolutions, within
    # MAX_REVOLUTIONS, so every schedule the schema allows can be played.
    runs: Int = Field(2, ge=1, le=6)
    k_min: Int = Field(1, ge=1, le=100)
    k_max: Int = Field(10, ge=1, le=100)

    @model_validator(mode="after")
    def _k_range(self) -> PaperExploration:
        if self.k_max < self.k_min:
            raise ValueError("k_max must be >= k_min")
        return self


class RandomExploration(StrictIn):
    schedule: Literal["random"]
    revolutions: Int = Field(ge=1, le=MAX_REVOLUTIONS)
    p_a1: float = Field(0.5, ge=0, le=1)
    seed: Seed = 0


_PLAN_ITEM = rf"\s*(?:{'|'.join(ACTION_NAMES)})\s*(?:\*\s*[1-9][0-9]{{0,5}}\s*)?"
# What parse_plan reads, so that a plan the schema allows parses (the total is checked there).
PLAN_PATTERN = rf"^{_PLAN_ITEM}(?:,{_PLAN_ITEM})*$"


class PlanExploration(StrictIn):
    schedule: Literal["plan"]
    plan: str = Field(min_length=1, max_length=10_000, pattern=PLAN_PATTERN)


ExplorationIn = Annotated[
    PaperExploration | RandomExploration | PlanExploration, Field(discriminator="schedule")
]


class EvaluationIn(StrictIn):
    policy_id: Id
    revolutions: Int = Field(1000, ge=1, le=MAX_REVOLUTIONS)
    alpha: Alpha


class ControlIn(StrictIn):
    policy_id: Id | None = None  # None: the active policy


class TransitionOut(BaseModel):
    index: int
    start_h_bar: float | None
    action: ActionName
    h_bar: float | None
    cost: float
    valid: bool
    start_features: list[float | None]
    features: list[float | None]


class FrameOut(BaseModel):
    index: int
    t: float
    h: float | None
    ball: tuple[float, float] | None
    patch: tuple[float, float] | None
    ok: bool
    targets: tuple[int, int]
    revolution: int
    # Its image in the run's video: at video_pts × the video's frame_period_s (RunOut.video);
    # None when not in it.
    video_pts: int | None = None


FeatureName = Literal["h_bar", "h_std", "phase", "h_slope", "prev_action"]


class ModelIn(StrictIn):
    run_ids: list[Id] = Field(min_length=1, max_length=MAX_FIT_RUNS)
    alpha: Alpha
    n_states: Int = Field(10, ge=1, le=MAX_STATES)
    method: Literal["kmeans", "uniform", "product"] = "kmeans"
    seeds: list[Seed] = Field(
        default_factory=lambda: [0, 1, 2, 3, 4], min_length=1, max_length=MAX_SEEDS
    )
    # The state's features (H̄ is always one: the reward is H̄); "phase" is a (cos, sin) pair.
    features: list[FeatureName] = Field(
        default_factory=lambda: ["h_bar"], min_length=1, max_length=len(FEATURE_NAMES)
    )

    @field_validator("seeds")
    @classmethod
    def _states_times_seeds(cls, seeds: list[int], info: ValidationInfo) -> list[int]:
        n_states = info.data.get("n_states")
        if n_states is not None and n_states * len(seeds) > MAX_STATE_SEEDS:
            raise ValueError(
                f"n_states × seeds = {n_states} × {len(seeds)} is more than {MAX_STATE_SEEDS}"
            )
        return seeds


class FitJobOut(BaseModel):
    """A fit as it goes: its place in the queue, the stage it is in, stages done of all, then the
    model or the error."""

    id: int
    status: FitJobStatus
    stage: str = Field(description='what the fit does now, e.g. "seed 2: estimated the MDP"')
    done: int = Field(description="stages of the fit done")
    total: int = Field(description="stages of the fit: three per k-means seed")
    model_id: int | None = None
    error: str | None = None
    error_field: str | None = Field(None, description="the request field a failed fit names")
    queue_position: int | None = Field(
        None, description='its place among the fits waiting (1: next to run) while "queued"'
    )

    @classmethod
    def of(cls, job: FitJob) -> FitJobOut:
        return cls.model_validate(job, from_attributes=True)


class SeedModelOut(BaseModel):
    seed: int | None
    centers: list[list[float]]
    # The standardisation of the centres' columns, (x − mean) / scale; null: feature units.
    mean: list[float] | None = None
    scale: list[float] | None = None
    exact_column: int | None = None
    counts: list[list[list[int]]]
    P: list[list[list[float]]]
    R: list[list[float | None]]
    available: list[list[bool]]
    policy: list[int]
    gain: float | None
    bias: list[float | None]
    theta: float | None
    is_threshold: bool
    initial_state: int


class ModelOut(BaseModel):
    id: int
    created_at: UtcDatetime
    run_ids: list[int]
    rigs: list[str]
    alpha: float
    n_states: int
    method: str
    features: list[str]
    seeds: list[int]
    theta: float | None
    theta_is_infinite: bool
    r_hat: float | None
    transitions_used: int
    per_seed: list[SeedModelOut]
    # The code and the exact inputs of the fit; None for fits from before it was recorded.
    provenance: dict[str, Any] | None = None

    @classmethod
    def of(cls, model: StoredModel) -> ModelOut:
        """The stored fit (`FittedModel.to_dict`, the one model schema) with JSON numbers: an
        infinite gain or θ is null."""
        per_seed = [
            SeedModelOut.model_validate(
                seed
                | {"gain": finite_or_none(seed["gain"]), "theta": finite_or_none(seed["theta"])}
            )
            for seed in model.seed_models
        ]
        fields = {name: getattr(model, name) for name in cls.model_fields if name != "per_seed"}
        return cls(**fields, per_seed=per_seed)


# The most grid cells along one axis of GET /api/models/{id}/regions.
MAX_REGION_CELLS = 200
# The largest |bound| of a regions grid: far beyond any feature's range (H̄ in px, cos and sin,
# px per frame, an action index), and small enough that the grid's width, its cells and their
# centres are finite numbers (1.8e308 overflowed them to ∞, answered as null).
MAX_REGION_BOUND = 1e9
RegionBound = Annotated[
    float, Field(allow_inf_nan=False, ge=-MAX_REGION_BOUND, le=MAX_REGION_BOUND)
]


class RegionsQuery(BaseModel):
    """A grid over two feature columns, [x_min, x_max] × [y_min, y_max] in nx × ny cells."""

    model_config = ConfigDict(extra="forbid")

    x: FeatureColumn = "h_bar"
    y: FeatureColumn
    x_min: RegionBound
    x_max: RegionBound
    y_min: RegionBound
    y_max: RegionBound
    nx: int = Field(80, ge=1, le=MAX_REGION_CELLS)
    ny: int = Field(60, ge=1, le=MAX_REGION_CELLS)
    seed_index: int = Field(0, ge=0, le=MAX_SEEDS - 1, description="which of per_seed")

    @field_validator("x_max", "y_max")
    @classmethod
    def _above_min(cls, high: float, info: ValidationInfo) -> float:
        low = info.data.get(f"{info.field_name[0]}_min")
        if low is not None and not high > low:
            raise ValueError(f"{info.field_name} must be more than {low}, got {high}")
        return high


class RegionsOut(BaseModel):
    """One seed's states and the action its table takes, per cell of the grid (rows along y)."""

    x_column: str
    y_column: str
    seed: int | None
    x: list[float] = Field(description="the cells' centres along x")
    y: list[float] = Field(description="the cells' centres along y")
    states: list[list[int]] = Field(description="[y][x] the grounded state of each cell")
    actions: list[list[ActionName]] = Field(description="[y][x] the action the policy takes")
    reads: list[str] = Field(description="the columns the seed's policy reads (H̄ first)")
    held: dict[str, float] = Field(description="the value of each other column the policy reads")


class ModelPolicyIn(StrictIn):
    kind: Literal["model"]
    model_id: Id


class ThresholdPolicyIn(StrictIn):
    kind: Literal["threshold"]
    theta: float = Field(allow_inf_nan=False)


class ConstantPolicyIn(StrictIn):
    kind: Literal["constant"]
    action: ActionName


PolicyIn = Annotated[
    ModelPolicyIn | ThresholdPolicyIn | ConstantPolicyIn, Field(discriminator="kind")
]


class PolicyOut(BaseModel):
    id: int
    rig: str
    kind: Literal["model", "threshold", "constant"]
    params: dict[str, Any]
    model_id: int | None
    active: bool
    created_at: UtcDatetime
    label: str

    @classmethod
    def of(cls, policy: StoredPolicy) -> PolicyOut:
        return cls.model_validate(policy, from_attributes=True)


# A PUT replaces the whole set, so every field is required (with the ranges of VisionThresholds).
class _StrictThresholds(VisionThresholds):
    model_config = ConfigDict(strict=True)


VisionThresholdsIn = create_model(
    "VisionThresholdsIn",
    __base__=_StrictThresholds,
    **{
        name: (
            Annotated[field.annotation, *field.metadata, INTEGRAL_FLOAT],
            ...,
        )
        for name, field in VisionThresholds.model_fields.items()
    },
)


# A re-vision changes some of the recorded thresholds: a field left out keeps the recording's.
ThresholdsChange = create_model(
    "ThresholdsChange",
    __config__=ConfigDict(strict=True, extra="forbid"),
    **{
        name: (Annotated[field.annotation, *field.metadata, INTEGRAL_FLOAT] | None, None)
        for name, field in VisionThresholds.model_fields.items()
    },
)


class RevisionIn(StrictIn):
    """The vision thresholds to see a run's video again with; those not given are the run's."""

    thresholds: ThresholdsChange

"""Request and response bodies of the API (docs/api.md is the contract)."""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, BaseModel, Field, create_model, model_validator

from app.control.schedules import paper_schedule
from app.vision.detect import Detection
from app.vision.thresholds import VisionThresholds


def _as_utc(value: datetime) -> datetime:
    """SQLite hands back naive datetimes; everything stored is UTC."""
    return value if value.tzinfo is not None else value.replace(tzinfo=UTC)


UtcDatetime = Annotated[datetime, AfterValidator(_as_utc)]
Alpha = Annotated[float, Field(ge=0, allow_inf_nan=False)]
ActionName = Literal["a0", "a1"]
RunKind = Literal["exploration", "evaluation", "control"]
RunStatus = Literal["running", "completed", "aborted", "failed"]


class RunOut(BaseModel):
    id: int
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
    h_bar: float | None = None
    c_bar: float | None = None
    r_bar: float | None = None


class LoopStatsOut(BaseModel):
    ticks: int
    overruns: int
    detection_failures: int
    clamped_targets: int
    tick_p50_ms: float
    tick_p99_ms: float
    lateness_ms: float
    section_p99_ms: dict[str, float]
    recorder_backlog: int
    recorder_failures: int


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


class RigOut(BaseModel):
    mode: Literal["idle", "exploration", "control", "evaluation", "estop"]
    run_id: int | None
    run: RunOut | None
    active_policy_id: int | None
    estop_reason: str | None
    faults: list[str]
    stats: LoopStatsOut
    last_detection: DetectionOut | None
    rig: str
    sim_speed: float


class PaperExploration(BaseModel):
    schedule: Literal["paper"]
    runs: int = Field(2, ge=1, le=100)
    k_min: int = Field(1, ge=1)
    k_max: int = Field(10, ge=1, le=100)

    @model_validator(mode="after")
    def _k_range(self) -> PaperExploration:
        if self.k_max < self.k_min:
            raise ValueError("k_max must be >= k_min")
        return self

    def actions(self) -> list[str]:
        return [a for run in paper_schedule(self.runs, self.k_min, self.k_max) for a in run]


class RandomExploration(BaseModel):
    schedule: Literal["random"]
    revolutions: int = Field(ge=1, le=1_000_000)
    p_a1: float = Field(0.5, ge=0, le=1)
    seed: int = 0


class PlanExploration(BaseModel):
    schedule: Literal["plan"]
    plan: str = Field(min_length=1, max_length=10_000)


ExplorationIn = Annotated[
    PaperExploration | RandomExploration | PlanExploration, Field(discriminator="schedule")
]


class EvaluationIn(BaseModel):
    policy_id: int
    revolutions: int = Field(1000, ge=1, le=1_000_000)
    alpha: Alpha


class ControlIn(BaseModel):
    policy_id: int | None = None  # None: the active policy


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


class FramesPage(BaseModel):
    total: int
    offset: int
    items: list[FrameOut]


class ModelIn(BaseModel):
    run_ids: list[int] = Field(min_length=1)
    alpha: Alpha
    n_states: int = Field(10, ge=1, le=1000)
    method: Literal["kmeans", "uniform"] = "kmeans"
    seeds: list[int] = Field(default_factory=lambda: [0, 1, 2, 3, 4], min_length=1, max_length=50)


class SeedModelOut(BaseModel):
    seed: int | None
    centers: list[list[float]]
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
    alpha: float
    n_states: int
    method: str
    seeds: list[int]
    theta: float | None
    theta_is_infinite: bool
    r_hat: float | None
    transitions_used: int
    per_seed: list[SeedModelOut]


class ModelPolicyIn(BaseModel):
    kind: Literal["model"]
    model_id: int


class ThresholdPolicyIn(BaseModel):
    kind: Literal["threshold"]
    theta: float = Field(allow_inf_nan=False)


class ConstantPolicyIn(BaseModel):
    kind: Literal["constant"]
    action: ActionName


PolicyIn = Annotated[
    ModelPolicyIn | ThresholdPolicyIn | ConstantPolicyIn, Field(discriminator="kind")
]


class PolicyOut(BaseModel):
    id: int
    kind: Literal["model", "threshold", "constant"]
    params: dict[str, Any]
    model_id: int | None
    active: bool
    created_at: UtcDatetime
    label: str


# A PUT replaces the whole set, so every field is required (with the ranges of VisionThresholds).
VisionThresholdsIn = create_model(
    "VisionThresholdsIn",
    __base__=VisionThresholds,
    **{
        name: (Annotated[field.annotation, *field.metadata], ...)
        for name, field in VisionThresholds.model_fields.items()
    },
)

"""What a stored run, transition and frame may hold, as pydantic schemas.

The API answers with these literals and bounds (app.api.schemas imports them), and an imported
dataset is checked against the schemas row by row before anything is written, so that no row
reaches the database that the API could not answer with.
"""

from __future__ import annotations

import math
from datetime import datetime
from typing import Annotated, Any, Literal, NotRequired

from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    Strict,
    model_validator,
)
from typing_extensions import TypedDict

from app.storage.models import RIG_NAME_LENGTH, as_utc
from app.vision.features import FEATURE_NAMES

# Ids stay within the databases' int64 (beyond it a driver raises OverflowError instead of
# finding nothing) and within what the UI's JavaScript numbers hold exactly (2⁵³ − 1).
MAX_ID = 2**53 - 1
# The largest value of an integer column on PostgreSQL (32-bit): beyond it an insert fails.
MAX_INTEGER = 2**31 - 1
ActionName = Literal["a0", "a1"]
RunKind = Literal["exploration", "evaluation", "control"]
RunStatus = Literal["running", "completed", "aborted", "failed"]
# One literal per recorded feature column ("phase" is two: phase_cos, phase_sin).
FeatureColumn = Literal[FEATURE_NAMES]


def _no_nul(text: str) -> str:
    """Text without NUL, which PostgreSQL stores in no text or JSON column."""
    if "\x00" in text:
        raise ValueError("contains a NUL character")
    return text


def _finite_json(value: Any) -> Any:
    """A JSON value whose every number is finite (the API's JSON cannot carry NaN or ∞) and
    whose every string is NUL-free."""
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"{value} is not a finite number")
    if isinstance(value, str):
        _no_nul(value)
    elif isinstance(value, dict):
        for key, item in value.items():
            _no_nul(key)
            _finite_json(item)
    elif isinstance(value, list):
        for item in value:
            _finite_json(item)
    return value


FiniteJson = Annotated[dict[str, Any], AfterValidator(_finite_json)]
Text = Annotated[str, AfterValidator(_no_nul)]
# A count or an index that is stored in an integer column: 2³¹ − 1 frames of 90 ms are six years.
Count = Annotated[int, Field(ge=0, le=MAX_INTEGER)]
# A count of a BIGINT column (a video's bytes) or of none (a file's rows).
LargeCount = Annotated[int, Field(ge=0, le=MAX_ID)]
Finite = Annotated[float, Field(allow_inf_nan=False)]
# A measurement: a finite number, or None when it was not measured.
Measured = Finite | None
FeatureVector = Annotated[list[Measured], Field(max_length=len(FEATURE_NAMES))]
Notch = Annotated[int, Field(ge=0, le=254)]
# Datetimes arrive as ISO 8601 text in a manifest: the one field lax about its input type. Any
# offset is converted to UTC (SQLite would keep the wall-clock time and drop the offset); a time
# without one is UTC, as every dataset exported from SQLite has written it.
Timestamp = Annotated[datetime, Strict(False), AfterValidator(as_utc)]


# A stored row: a bool is not a number and a string is not a number either.
ROW_CONFIG = ConfigDict(strict=True, extra="forbid")


class _Record(BaseModel):
    model_config = ROW_CONFIG


class RunRecord(_Record):
    """A run's columns as a dataset carries them (`id` is its id where it was recorded)."""

    id: Annotated[int, Field(ge=1, le=MAX_ID)]
    rig: Text = Field(min_length=1, max_length=RIG_NAME_LENGTH)
    kind: RunKind
    status: RunStatus
    schedule: Text | None = Field(max_length=16)
    params: FiniteJson
    alpha: Annotated[float, Field(ge=0, allow_inf_nan=False)] | None
    started_at: Timestamp
    ended_at: Timestamp | None
    revolutions_done: Count
    revolutions_planned: Count | None
    reason: Text | None = Field(max_length=200)
    feature_names: list[FeatureColumn] = Field(max_length=len(FEATURE_NAMES))
    provenance: FiniteJson | None

    @model_validator(mode="after")
    def _consistent(self) -> RunRecord:
        if len(set(self.feature_names)) != len(self.feature_names):
            raise ValueError(f"feature_names repeats a name: {self.feature_names}")
        if self.kind == "evaluation" and self.alpha is None:
            raise ValueError("an evaluation run needs its alpha")
        return self


class TransitionRecord(TypedDict):
    """One revolution: start features, action, features after, cost. (A dict, not a model: a
    dataset holds up to millions of rows, and pydantic checks a TypedDict without building an
    object per row.)"""

    __pydantic_config__ = ROW_CONFIG  # type: ignore[misc]

    run_id: int
    index: Count
    action: ActionName
    cost: Annotated[float, Field(ge=0, allow_inf_nan=False)]
    start_h_bar: Measured
    h_bar: Measured
    start_features: FeatureVector
    features: FeatureVector
    valid: bool


class FrameRecord(TypedDict):
    """One tick: the detection and the targets commanded. A position is both coordinates or
    neither (POSITIONS), which a dataset's reader checks across the columns."""

    __pydantic_config__ = ROW_CONFIG  # type: ignore[misc]

    run_id: int
    index: Count
    revolution: Count
    t: Finite
    h: Measured
    ball_x: Measured
    ball_y: Measured
    patch_x: Measured
    patch_y: Measured
    ok: bool
    target_1: Notch
    target_2: Notch
    # Its place in the run's video (pts in loop periods); a dataset of format 1 has none.
    video_pts: NotRequired[Count | None]


POSITIONS = (("ball_x", "ball_y"), ("patch_x", "patch_y"))

"""A run as the service hands it out: the stored run's columns and an evaluation's score, a plain
object (no ORM row) for the status, the live stream and the API."""

from __future__ import annotations

from dataclasses import dataclass, replace
from datetime import datetime
from typing import Any

from app.service.stored import StoredVideo
from app.storage.models import Run


@dataclass(frozen=True)
class RunState:
    """A run as the service knows it while it goes: the stored run's columns, kept up to date in
    memory, and an evaluation's H̄, C̄ and R̄ = H̄ − α·C̄ over its valid revolutions so far."""

    id: int
    rig: str
    kind: str
    status: str
    schedule: str | None
    params: dict[str, Any]
    policy_id: int | None
    alpha: float | None
    started_at: datetime
    ended_at: datetime | None
    revolutions_done: int
    revolutions_planned: int | None
    reason: str | None
    feature_names: list[str]
    settle_h_bars: list[float | None]
    provenance: dict[str, Any] | None
    h_bar: float | None = None
    c_bar: float | None = None
    r_bar: float | None = None
    video: StoredVideo | None = None  # a stored run's; the live run's is still being written

    @classmethod
    def of(cls, run: Run) -> RunState:
        """The stored run as it starts (every column; TypeError if the table gained one)."""
        return cls(**{column.key: getattr(run, column.key) for column in Run.__table__.columns})

    @classmethod
    def stored(cls, run: Run) -> RunState:
        """The stored run with its video, if it has one."""
        video = None if run.video is None else StoredVideo.of(run.video)
        return replace(cls.of(run), video=video)

    def scored(self, h_bar: float, c_bar: float) -> RunState:
        """An evaluation with its H̄ and C̄, and R̄ = H̄ − α·C̄; other runs are not scored."""
        if self.kind != "evaluation":
            return self
        return replace(self, h_bar=h_bar, c_bar=c_bar, r_bar=h_bar - self.alpha * c_bar)

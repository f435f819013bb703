"""The messages the service publishes to WS /api/live: plain dicts carrying its own objects
(`RunState`, `FitJob`), which app.api.live_schemas validates and writes as JSON."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from app.control.events import FrameEvent, RevolutionEvent
from app.service.run_state import RunState

if TYPE_CHECKING:  # app.service.fit_jobs publishes through this module
    from app.service.fit_jobs import FitJob

Publish = Callable[[dict[str, Any]], None]


def frame_message(event: FrameEvent, run_id: int | None) -> dict[str, Any]:
    return {
        "type": "frame",
        "t": event.t_s,
        "index": event.tick,
        "h": event.detection.h_px,
        "ok": event.detection.ok,
        "action": event.action,
        "targets": event.targets,
        "mode": event.mode.value,
        "run_id": run_id,
    }


def revolution_message(
    event: RevolutionEvent, run_id: int | None, state: int | None
) -> dict[str, Any]:
    return {
        "type": "revolution",
        "run_id": run_id,
        "index": event.index,
        "h_bar": event.features.h_bar if event.features.valid else None,
        "action": event.action,
        "state": state,
        "valid": event.valid,
        "settling": event.settling,
    }


def run_message(run: RunState) -> dict[str, Any]:
    """A run started, changed or ended."""
    return {"type": "run", "run": run}


def fit_message(job: FitJob) -> dict[str, Any]:
    """A fit job changed."""
    return {"type": "fit", "job": job}

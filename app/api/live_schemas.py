"""The messages of WS /api/live, as pydantic models: each message is validated and written by
them, and they are in the OpenAPI schema (component `LiveMessage`) so that the UI's types are
generated from them like every route's.

The service publishes plain dicts carrying its own objects (`RunState`, `FitJob`); these models
read those objects by attribute into their API schemas (`RunOut`, `FitJobOut`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Annotated, Any, Literal

from fastapi import FastAPI
from pydantic import BaseModel, ConfigDict, Field, TypeAdapter

from app.api.schemas import ActionName, FitJobOut, RunOut
from app.control.programs import Mode

SCHEMA_NAME = "LiveMessage"


class FrameMessage(BaseModel):
    """One tick: the frame's H and the targets commanded right after it."""

    model_config = ConfigDict(extra="forbid")

    type: Literal["frame"]
    t: float = Field(description="the frame's time, s")
    index: int = Field(description="the loop's tick")
    h: float | None = Field(description="H, px; null when the frame shows no ball and patch")
    ok: bool
    action: ActionName | None
    targets: tuple[int, int] = Field(description="joint targets, notches")
    mode: Mode
    run_id: int | None = Field(description="the run this frame belongs to, if any")


class RevolutionMessage(BaseModel):
    """One revolution: its H̄, action and state, and whether it was a hold before the run's first
    transition (`settling`: no transition of the run)."""

    model_config = ConfigDict(extra="forbid")

    type: Literal["revolution"]
    run_id: int | None = Field(description="the run it is a transition of; null for a hold")
    index: int
    h_bar: float | None
    action: ActionName | None
    state: int | None = Field(description="the model's state, for a model's policy")
    valid: bool
    settling: bool


class RunMessage(BaseModel):
    """A run started, changed or ended."""

    model_config = ConfigDict(extra="forbid")

    type: Literal["run"]
    run: RunOut


class FitMessage(BaseModel):
    """A fit job changed."""

    model_config = ConfigDict(extra="forbid")

    type: Literal["fit"]
    job: FitJobOut


LiveMessage = Annotated[
    FrameMessage | RevolutionMessage | RunMessage | FitMessage, Field(discriminator="type")
]
LIVE_MESSAGE: TypeAdapter[LiveMessage] = TypeAdapter(LiveMessage)


def message_json(message: dict[str, Any]) -> bytes:
    """A published message as JSON, validated by its model (the service's runs and fit jobs
    read into their API schemas)."""
    return LIVE_MESSAGE.dump_json(LIVE_MESSAGE.validate_python(message, from_attributes=True))


def document_live_messages(app: FastAPI) -> None:
    """Add `LiveMessage` and the models it names to the app's OpenAPI components (FastAPI leaves
    WebSocket routes out of the schema)."""
    build: Callable[[], dict[str, Any]] = app.openapi

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            schema = build()
            live = LIVE_MESSAGE.json_schema(
                mode="serialization", ref_template="#/components/schemas/{model}"
            )
            components = schema.setdefault("components", {}).setdefault("schemas", {})
            for name, model in live.pop("$defs").items():
                # A model the routes name too is FastAPI's already (its output form: no defaults).
                if _fields(components.setdefault(name, model)) != _fields(model):
                    raise RuntimeError(f"the live messages' {name} is not the API's {name}")
            components[SCHEMA_NAME] = live | {"description": "a message of WS /api/live"}
        return app.openapi_schema

    app.openapi = openapi


def _fields(schema: dict[str, Any]) -> tuple[Any, ...]:
    return schema.get("title"), sorted(schema.get("properties", {})), schema.get("enum")

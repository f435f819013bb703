"""Dependencies of the routes: a database session, the services, the newest camera frame, errors."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Annotated

from fastapi import Depends, HTTPException, Path, Request
from sqlalchemy.orm import Session, sessionmaker
from starlette.convertors import Convertor, register_url_convertor

from app.api.schemas import MAX_ID
from app.config import Settings
from app.service.camera_feed import CameraFeed
from app.service.experiments import ExperimentService
from app.service.fits import FitService
from app.service.rig_service import RigService
from hardware.interfaces import Frame


def get_db(request: Request) -> Iterator[Session]:
    with request.app.state.session_factory() as session:
        yield session


# The services' dependencies are async: FastAPI runs a sync one on a worker thread, and each hop
# to a thread and back waits for the GIL behind the event loop (GET /api/rig at 100 Hz, say).
async def get_session_factory(request: Request) -> sessionmaker:
    return request.app.state.session_factory


async def get_rig(request: Request) -> RigService:
    return request.app.state.rig


async def get_settings(request: Request) -> Settings:
    return request.app.state.settings


async def get_camera_feed(request: Request) -> CameraFeed:
    return request.app.state.camera_feed


async def get_fits(request: Request) -> FitService:
    return request.app.state.fits


async def get_experiments(request: Request) -> ExperimentService:
    return request.app.state.experiments


# Closed as the route returns, before its response is sent: a streamed body (a CSV of a run's
# transitions to a slow client, say) never holds a pooled connection for the request's session.
SessionDep = Annotated[Session, Depends(get_db, scope="function")]
# For a streamed body that reads the database as it is sent, in a session of its own.
SessionFactoryDep = Annotated[sessionmaker, Depends(get_session_factory)]
RigDep = Annotated[RigService, Depends(get_rig)]
CameraFeedDep = Annotated[CameraFeed, Depends(get_camera_feed)]
FitsDep = Annotated[FitService, Depends(get_fits)]
ExperimentsDep = Annotated[ExperimentService, Depends(get_experiments)]
SettingsDep = Annotated[Settings, Depends(get_settings)]


async def get_newest_frame(rig: RigDep) -> Frame:
    """The loop's newest camera frame; 503 before the first."""
    frame = rig.newest_frame
    if frame is None:
        raise HTTPException(503, "no camera frame yet")
    return frame


NewestFrameDep = Annotated[Frame, Depends(get_newest_frame)]


class IdConvertor(Convertor[str]):
    """`{name:id}`: a path segment that reads as an integer, signed and of any length, so that
    `/api/runs/control` is not a run id (GET on it is 405, not 422) while `/api/runs/-1` or
    `/api/runs/99999999999999999999` still reach the route and get 422 naming the parameter."""

    regex = "-?[0-9]+"

    def convert(self, value: str) -> str:
        return value  # FastAPI parses and bounds it (IdPath)

    def to_string(self, value: str) -> str:
        return str(value)


register_url_convertor("id", IdConvertor())
# Every `{..._id:id}` path parameter: a database id, so 422 beyond int64 rather than a driver error.
IdPath = Annotated[int, Path(ge=1, le=MAX_ID)]


def unprocessable(field: str, message: str, where: str = "body") -> HTTPException:
    """A 422 shaped like FastAPI's validation errors, naming the field in the body (or query)."""
    return HTTPException(
        422, [{"loc": [where, field], "msg": f"{field}: {message}", "type": "value_error"}]
    )

"""The app factory: its lifespan migrates the database and runs the rig's loop and recorder."""

from __future__ import annotations

import asyncio
import gc
import logging
import sys
from collections.abc import AsyncIterator
from contextlib import ExitStack, asynccontextmanager

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.middleware.cors import CORSMiddleware
from fastapi.responses import JSONResponse

from app.api import docs
from app.api.body_limit import BodySizeLimit
from app.api.client_slots import ClientSlots
from app.api.edge import BrowserGuard
from app.api.errors import internal_error, invalid_request, method_not_allowed
from app.api.live_schemas import document_live_messages, message_json
from app.api.log_scrub import scrub_request_logs
from app.api.main import api_router
from app.api.security import (
    CSRF_HEADER,
    NO_AUTH_WARNING,
    SessionStore,
    generate_token,
    ready_url,
)
from app.api.sign_in_limit import SignInLimit
from app.api.ui_mount import ui_mount
from app.config import Settings
from app.control.loop import LoopConflict
from app.service.broadcast import Broadcaster
from app.service.camera_feed import CameraFeed
from app.service.errors import Conflict, NotFound
from app.service.experiments import ExperimentService
from app.service.fit_jobs import FitJobs
from app.service.fit_worker import FitWorker
from app.service.fits import FitService
from app.service.rig_choice import rig_config, rig_name
from app.service.rig_service import RigService
from app.storage import lease
from app.storage.db import make_engine, make_recording_engine, make_session_factory
from app.storage.experiments import end_interrupted_experiments
from app.storage.lease import Holder
from app.storage.migrate import upgrade
from app.storage.policies import active_policy_id
from app.storage.recorder import end_interrupted_runs
from app.storage.rig_settings import stored_thresholds

log = logging.getLogger(__name__)
# A worker that is not warm by then makes the first fit slow, not the server unavailable.
FIT_WARM_UP_WAIT_S = 60.0


@asynccontextmanager
async def lifespan(app: FastAPI) -> AsyncIterator[None]:
    settings: Settings = app.state.settings
    with ExitStack() as cleanup:
        fit_worker = FitWorker()
        cleanup.callback(fit_worker.shutdown)
        if settings.fit_warm_up:  # in its own process, alongside the rest of the start-up
            fit_worker.warm_up()
        config = rig_config(settings)
        name = rig_name(settings, config)
        upgrade(settings.db_url, name)
        engine = make_engine(settings.db_url)
        cleanup.callback(engine.dispose)
        session_factory = make_session_factory(engine)
        # The recorder's and the heartbeat's own connections: no request can take them.
        recording_engine = make_recording_engine(settings.db_url)
        cleanup.callback(recording_engine.dispose)
        recording = make_session_factory(recording_engine)
        holder = Holder.this_process()
        try:
            lease.acquire(recording, name, holder)
        except lease.RigLeaseHeld as held:
            log.error("%s", held)
            raise
        heartbeat = lease.Heartbeat(recording, name, holder)
        heartbeat.start()
        cleanup.callback(heartbeat.stop)
        with session_factory.begin() as session:
            end_interrupted_runs(session, name)
            end_interrupted_experiments(session, name)
            active_policy = active_policy_id(session, name)
            thresholds = stored_thresholds(session, name)
        broadcaster = Broadcaster(asyncio.get_running_loop(), message_json)
        cleanup.callback(broadcaster.close)
        rig = RigService(settings, config, recording, broadcaster.publish)
        cleanup.callback(rig.close)
        heartbeat.on_lost = lambda: rig.loop.fault(f"the lease of rig {name!r} was taken over")
        rig.active_policy_id = active_policy
        if thresholds is not None:  # calibrated from the API: they override the rig file's [vision]
            rig.loop.thresholds = thresholds
        app.state.session_factory = session_factory
        app.state.broadcaster = broadcaster
        app.state.rig = rig
        app.state.fit_worker = fit_worker
        fit_jobs = FitJobs(broadcaster.publish)
        app.state.fits = FitService(
            settings.db_url,
            session_factory,
            fit_worker,
            fit_jobs,
            settings.max_queued_fits,
            settings.max_fit_transitions,
        )
        app.state.fits.start()
        app.state.experiments = ExperimentService(settings.db_url, session_factory, name, config)
        app.state.camera_feed = CameraFeed(rig.loop)
        keep_out_of_full_collections(cleanup)  # before the loop thread runs: no pause for it
        rig.start()
        # Ready means ready to fit at full speed, the first fit included.
        await fit_worker.until_warm(FIT_WARM_UP_WAIT_S)
        if settings.no_auth:
            print(NO_AUTH_WARNING, file=sys.stderr, flush=True)
        elif app.state.token_generated:  # the one place a token is ever written out
            print(f"Gyre is ready; open {ready_url(settings)}", flush=True)
        try:
            yield
        finally:
            await app.state.fits.stop()
            await app.state.experiments.stop()


def keep_out_of_full_collections(cleanup: ExitStack) -> None:
    """Freeze what start-up made (modules, the app, the rig) until shutdown: the collector's full
    passes then skip it. Each such pass over it held the GIL for 270 ms while serving, an overrun
    of the control loop."""
    gc.collect()
    gc.freeze()
    cleanup.callback(gc.unfreeze)  # collectable again once the app is gone (tests make many)


async def conflict(_request: Request, error: Exception) -> JSONResponse:
    return JSONResponse({"detail": str(error)}, status_code=409)


async def not_found(_request: Request, error: Exception) -> JSONResponse:
    return JSONResponse({"detail": str(error)}, status_code=404)


def create_app(settings: Settings | None = None) -> FastAPI:
    """The Gyre server for these settings (default: from GYRE_ environment variables)."""
    settings = settings or Settings()
    generated = settings.token is None and not settings.no_auth
    if generated:
        settings = settings.model_copy(update={"token": generate_token()})
    scrub_request_logs()
    # The schema and the documentation pages are routes of app/api/docs.py, behind a token.
    app = FastAPI(title="Gyre", lifespan=lifespan, openapi_url=None, docs_url=None, redoc_url=None)
    app.state.settings = settings
    app.state.token_generated = generated
    app.state.sessions = SessionStore(lifetime_s=settings.session_lifetime_s)
    app.state.sign_in_limit = SignInLimit(settings.sign_in_failures_per_minute)
    reserved = settings.operator_reserved_clients
    app.state.live_slots = ClientSlots(
        settings.max_live_clients, reserved, "live clients", "GYRE_MAX_LIVE_CLIENTS"
    )
    app.state.mjpeg_slots = ClientSlots(
        settings.max_mjpeg_clients, reserved, "camera streams", "GYRE_MAX_MJPEG_CLIENTS"
    )
    app.add_middleware(BodySizeLimit, max_bytes=settings.max_body_bytes)
    app.add_exception_handler(LoopConflict, conflict)
    app.add_exception_handler(Conflict, conflict)
    app.add_exception_handler(NotFound, not_found)
    app.add_exception_handler(405, method_not_allowed)
    app.add_exception_handler(RequestValidationError, invalid_request)
    app.add_exception_handler(Exception, internal_error)
    app.include_router(api_router)
    app.include_router(docs.openapi_router)
    if settings.docs:
        app.include_router(docs.router)
    document_live_messages(app)
    if settings.frontend_dir.is_dir():
        app.router.routes.append(ui_mount(settings.frontend_dir))
    if settings.cors_origins:
        app.add_middleware(
            CORSMiddleware,
            allow_origins=settings.cors_origins,
            allow_credentials=True,
            allow_methods=["*"],
            allow_headers=["Authorization", "X-Api-Key", CSRF_HEADER, "Content-Type"],
        )
    app.add_middleware(
        BrowserGuard,
        bound_host=settings.host,
        allowed_hosts=settings.allowed_hosts,
        cors_origins=settings.cors_origins,
    )
    return app

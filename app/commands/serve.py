"""`gyre serve`: run the HTTP server, its control loop and recorder on the configured rig."""

from __future__ import annotations

from typing import Annotated, Any

import typer
import uvicorn

from app.config import Settings
from app.main import create_app

# Open MJPEG streams never end by themselves; they must not hold up a shutdown for long.
GRACEFUL_SHUTDOWN_S = 5


def serve_settings(**flags: Any) -> Settings:
    """Settings from GYRE_ environment variables, with the flags that were given on top."""
    return Settings(**{name: value for name, value in flags.items() if value is not None})


def serve(
    host: Annotated[str | None, typer.Option(help="Address to listen on [GYRE_HOST].")] = None,
    port: Annotated[int | None, typer.Option(help="Port to listen on [GYRE_PORT].")] = None,
    rig: Annotated[str | None, typer.Option(help='"sim" or a rig TOML file [GYRE_RIG].')] = None,
    db: Annotated[str | None, typer.Option(help="SQLAlchemy database URL [GYRE_DB_URL].")] = None,
    sim_speed: Annotated[
        float | None,
        typer.Option(help="Simulated rig only: times faster than real time [GYRE_SIM_SPEED]."),
    ] = None,
) -> None:
    """Serve the API, the live stream and the UI; the database is migrated first."""
    settings = serve_settings(host=host, port=port, rig=rig, db_url=db, sim_speed=sim_speed)
    uvicorn.run(
        create_app(settings),
        host=settings.host,
        port=settings.port,
        timeout_graceful_shutdown=GRACEFUL_SHUTDOWN_S,
    )

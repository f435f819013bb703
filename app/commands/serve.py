"""`gyre serve`: run the HTTP server, its control loop and recorder on the configured rig."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer
from pydantic import ValidationError
from sqlalchemy import make_url

from app.config import Settings

# Open MJPEG streams never end by themselves; they must not hold up a shutdown for long.
GRACEFUL_SHUTDOWN_S = 5


def serve_settings(**flags: Any) -> Settings:
    """Settings from GYRE_ environment variables, with the flags that were given on top."""
    given = {name: value for name, value in flags.items() if value not in (None, [], False)}
    try:
        return Settings(**given)
    except ValidationError as error:
        messages = "; ".join(item["msg"].removeprefix("Value error, ") for item in error.errors())
        raise typer.BadParameter(messages) from None


def where_line(settings: Settings) -> str:
    """The start-up line that says where this server keeps its data."""
    database = make_url(settings.db_url).render_as_string(hide_password=True)
    videos = settings.video_dir if settings.video else "off (GYRE_VIDEO)"
    return f"Gyre's data directory: {settings.data_dir}; database: {database}; videos: {videos}"


def serve(
    host: Annotated[str | None, typer.Option(help="Address to listen on [GYRE_HOST].")] = None,
    port: Annotated[int | None, typer.Option(help="Port to listen on [GYRE_PORT].")] = None,
    rig: Annotated[str | None, typer.Option(help='"sim" or a rig TOML file [GYRE_RIG].')] = None,
    data_dir: Annotated[
        Path | None,
        typer.Option(
            help="Where the database is kept; default the user's data directory [GYRE_DATA_DIR]."
        ),
    ] = None,
    db: Annotated[
        str | None,
        typer.Option(help="SQLAlchemy database URL; default DATA_DIR/gyre.db [GYRE_DB_URL]."),
    ] = None,
    rig_name: Annotated[
        str | None,
        typer.Option(
            help="The rig's name in the database; default the rig file's [GYRE_RIG_NAME]."
        ),
    ] = None,
    sim_speed: Annotated[
        float | None,
        typer.Option(help="Simulated rig only: times faster than real time [GYRE_SIM_SPEED]."),
    ] = None,
    token: Annotated[
        str | None,
        typer.Option(
            help="The operator's token; generated and printed when not given [GYRE_TOKEN, "
            "better: other users of the machine can read command lines]."
        ),
    ] = None,
    viewer_token: Annotated[
        str | None,
        typer.Option(
            help="A read-only token: watch, and press e-stop, nothing else [GYRE_VIEWER_TOKEN]."
        ),
    ] = None,
    no_auth: Annotated[
        bool,
        typer.Option("--no-auth", help="No tokens at all; only on a loopback host [GYRE_NO_AUTH]."),
    ] = False,
    allowed_host: Annotated[
        list[str] | None,
        typer.Option(
            help="Accept this Host name too, besides localhost and --host; repeatable "
            "[GYRE_ALLOWED_HOSTS, comma-separated]."
        ),
    ] = None,
    cors_origin: Annotated[
        list[str] | None,
        typer.Option(
            help="Allow cross-origin requests from this origin (no CORS by default); "
            "repeatable [GYRE_CORS_ORIGINS, comma-separated]."
        ),
    ] = None,
    behind_proxy: Annotated[
        list[str] | None,
        typer.Option(
            help="The address of a reverse proxy in front of the server: its X-Forwarded-For "
            "and X-Forwarded-Proto are believed, no one else's; repeatable "
            "[GYRE_BEHIND_PROXY, comma-separated]."
        ),
    ] = None,
    docs: Annotated[
        bool,
        typer.Option(
            "--docs", help="Serve the API's documentation at /docs and /redoc [GYRE_DOCS]."
        ),
    ] = False,
) -> None:
    """Serve the API, the live stream and the UI; the database is migrated first."""
    settings = serve_settings(
        host=host,
        port=port,
        rig=rig,
        rig_name=rig_name,
        data_dir=data_dir,
        db_url=db,
        sim_speed=sim_speed,
        token=token,
        viewer_token=viewer_token,
        no_auth=no_auth,
        allowed_hosts=allowed_host,
        cors_origins=cors_origin,
        behind_proxy=behind_proxy,
        docs=docs,
    )
    # Imported here, not with the CLI: the other commands (fit, study, reproduce) need neither
    # the web server nor the service.
    import uvicorn

    from app.main import create_app
    from app.rig.config import RigConfigError
    from app.service.rig_choice import rig_config

    try:  # before the server starts: its start-up would bury the one line under a traceback
        rig_config(settings)
    except RigConfigError as error:
        typer.echo(f"gyre serve: {error}", err=True)
        raise typer.Exit(code=2) from None

    typer.echo(where_line(settings))
    uvicorn.run(create_app(settings), **uvicorn_options(settings))


def uvicorn_options(settings: Settings) -> dict[str, Any]:
    """How uvicorn serves the app (benchmarks/service_timing.py serves it so too)."""
    return {
        "host": settings.host,
        "port": settings.port,
        "timeout_graceful_shutdown": GRACEFUL_SHUTDOWN_S,
        # Forwarded headers name the client and the scheme (the sign-in limit's key, the
        # cookie's Secure flag): believed only from the proxy named, never by default.
        "proxy_headers": bool(settings.behind_proxy),
        "forwarded_allow_ips": settings.behind_proxy,
        # A WebSocket message is held to the request body's limit.
        "ws_max_size": settings.max_body_bytes,
        # No per-message compression: the live messages are a few hundred bytes of JSON, and
        # deflating each for each of a hundred viewers kept the event loop from answering
        # GET /api/rig (p99 ~19 ms with it; benchmarks/service_timing.py).
        "ws_per_message_deflate": False,
    }

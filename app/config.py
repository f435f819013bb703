"""The service's settings: one `Settings` read from `GYRE_` environment variables."""

from __future__ import annotations

import ipaddress
import os
from pathlib import Path
from typing import Annotated, Any

from pydantic import Field, SecretStr, field_validator, model_validator
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict
from sqlalchemy import make_url

from app.shipped import ui_dir
from app.storage.db import DatabaseUrlError, database_url
from app.storage.video_encoder import DEFAULT_PRESET, Preset, Scheduling

WILDCARD_HOSTS = frozenset({"", "0.0.0.0", "::"})
# A browser session ends this long after sign-in (a working day): a browser left signed in does
# not stay so.
SESSION_LIFETIME_S = 12 * 3600.0

# A list from the environment is comma-separated: GYRE_ALLOWED_HOSTS=lab-pc,lab-pc.local
CommaList = Annotated[list[str], NoDecode]


def data_dir() -> Path:
    """Where Gyre writes what it is not told to write elsewhere (the database, studies):
    GYRE_DATA_DIR, else the user's data directory (~/.local/share/gyre on Linux), never the
    directory a command happens to run in."""
    if given := os.environ.get("GYRE_DATA_DIR"):
        return Path(given).expanduser()
    from platformdirs import user_data_dir

    return Path(user_data_dir("gyre", appauthor=False))


def videos_beside(db_url: str, data_dir: Path) -> Path:
    """The runs' videos' default directory: `videos` beside an SQLite database file (a database
    given elsewhere keeps its videos with it, as its spill file), else data_dir/videos."""
    url = make_url(db_url)
    if url.get_backend_name() == "sqlite" and url.database not in (None, "", ":memory:"):
        return Path(url.database).expanduser().resolve().parent / "videos"
    return data_dir / "videos"


def is_loopback(host: str) -> bool:
    """Whether only this machine can reach an address bound to `host`."""
    if host.lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


class Settings(BaseSettings):
    """Where the server listens, which rig it drives, where it records, and who may use it."""

    # A refused setting must not print the token it came with.
    model_config = SettingsConfigDict(env_prefix="GYRE_", hide_input_in_errors=True)

    host: str = "127.0.0.1"
    port: int = 8000
    rig: str = Field("sim", description='"sim" or the path of a rig TOML file')
    rig_name: str | None = Field(
        None,
        pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$",
        description="the rig's name in the database; None: the rig file's `name` (sim: sim)",
    )
    data_dir: Path = Field(
        default_factory=data_dir, description="where the default database lives (see data_dir)"
    )
    db_url: str = Field("", description="SQLAlchemy URL; empty: SQLite data_dir/gyre.db")
    video: bool = Field(
        True, description="keep each run's camera frames as a video (GYRE_VIDEO=off: none)"
    )
    video_dir: Path | None = Field(
        None,
        description="where the runs' videos are written; default: `videos` beside an SQLite "
        "database file, data_dir/videos for any other database",
    )
    video_max_backlog_mb: float = Field(
        64.0,
        gt=0,
        description="camera frames waiting for the video encoder, in MB of images; a revolution "
        "that would pass it is dropped from the video (counted: stats.video_dropped_frames)",
    )
    video_encoder: Scheduling = Field(
        "idle",
        description="how the video encoder shares a busy machine: idle, only on CPU time nothing "
        "else wants (SCHED_IDLE: the loop's ticks first; on cores kept busy the video drops "
        "revolutions), or nice, at niceness 10 (it keeps a share; the ticks' timing pays)",
    )
    video_preset: Preset = Field(
        DEFAULT_PRESET,
        description="x264's speed against bytes: ultrafast takes less than half of veryfast's "
        "CPU time a frame for over twice its bytes (benchmarks/video_codecs.py), for a machine "
        "whose cores the loop and the video share at many times real time",
    )
    sim_speed: float = Field(1.0, gt=0, description="simulated rig only; 1 = real time")
    # Simulated rig only; None keeps the rig's one default (app.rig.config.RigConfig).
    seed: int | None = None
    loop_period_s: float | None = Field(None, gt=0)
    loop_fifo_priority: int = Field(
        20,
        ge=0,
        le=99,
        description="SCHED_FIFO priority of the control-loop thread while its ticks are at least "
        "2 ms apart (Linux; 0: the normal scheduler); refused without CAP_SYS_NICE, the loop runs "
        "at normal priority",
    )
    record_max_backlog: int = Field(
        500, ge=1, description="records waiting to be written before the rig e-stops"
    )
    record_give_up_s: float = Field(
        10.0, gt=0, description="how long a write may keep failing before the rig e-stops"
    )
    record_spill_dir: Path | None = Field(
        None,
        description="where records the database rejects are kept (app.storage.spill); None: "
        "beside an SQLite file, data_dir for PostgreSQL",
    )
    max_body_bytes: int = Field(
        1024 * 1024, ge=1, description="largest request body; more is refused with 413"
    )
    # A classroom watching one rig: 100 live clients and 20 camera streams, with room to spare
    # (benchmarks/service_timing.py holds the loop steady under that many).
    max_live_clients: int = Field(128, ge=1, description="WS /api/live clients at once")
    max_mjpeg_clients: int = Field(32, ge=1, description="camera.mjpg streams at once")
    operator_reserved_clients: int = Field(
        4,
        ge=0,
        description="of the live clients and of the camera streams, how many only the operator "
        "may take: viewers cannot crowd the operator out",
    )
    max_fit_transitions: int = Field(
        1_000_000,
        ge=1,
        description="the most transitions one fit reads into memory (10 of the longest "
        "schedules; benchmarks/fit_scale.py measures the time and memory of 10⁶)",
    )
    # 8: a fit of 200 000 transitions takes 8 s alone (10⁶: 31 s; benchmarks/fit_scale.py) and
    # they run one at a time, so the eighth waits about a minute (four at 10⁶) — five people's
    # fits, a couple each. A waiting fit holds its request only, so the bound is the wait, not
    # memory; past it a caller is told to come back (429, Retry-After) rather than kept waiting.
    max_queued_fits: int = Field(
        8, ge=1, description="fits waiting for the fit worker at once; past that 429"
    )
    fit_warm_up: bool = Field(
        True,
        description="start the fit worker and run a small fit at start-up (the server answers "
        "once it is done, or after 60 s), so that the first fit does not pay for the process "
        "and its imports",
    )
    frontend_dir: Path = Field(
        default_factory=ui_dir, description="built UI, served at / if present (app.shipped)"
    )
    token: SecretStr | None = Field(
        None, description="the operator's token; generated at start when not given"
    )
    viewer_token: SecretStr | None = Field(
        None, description="a read-only token: GET routes, the live stream, the camera and e-stop"
    )
    no_auth: bool = Field(False, description="no tokens at all; refused unless host is loopback")
    session_lifetime_s: float = Field(
        SESSION_LIFETIME_S, gt=0, description="a browser session ends this long after sign-in"
    )
    sign_in_failures_per_minute: int = Field(
        10, ge=1, description="wrong tokens a client may send POST /api/session in a minute"
    )
    allowed_hosts: CommaList = Field(
        [], description="Host header names accepted besides localhost and the bound host"
    )
    cors_origins: CommaList = Field([], description="origins allowed cross-origin requests")
    behind_proxy: CommaList = Field(
        [],
        description="addresses (or networks) of the reverse proxy in front of the server: only "
        "from them are X-Forwarded-For and X-Forwarded-Proto believed; none by default",
    )
    docs: bool = Field(
        False, description="serve the API's documentation at /docs and /redoc (with a token)"
    )

    @field_validator("allowed_hosts", "cors_origins", "behind_proxy", mode="before")
    @classmethod
    def _split_commas(cls, value: Any) -> Any:
        if isinstance(value, str):
            return [item.strip() for item in value.split(",") if item.strip()]
        return value

    @field_validator("cors_origins")
    @classmethod
    def _as_browsers_send_them(cls, origins: list[str]) -> list[str]:
        """An Origin header is scheme://host[:port], lower-case, without a trailing slash."""
        return [origin.lower().rstrip("/") for origin in origins]

    @field_validator("behind_proxy")
    @classmethod
    def _ip_networks(cls, addresses: list[str]) -> list[str]:
        """Proxies are named by address, so that no name lookup decides whom the server trusts."""
        for address in addresses:
            try:
                ipaddress.ip_network(address, strict=False)
            except ValueError:
                raise ValueError(
                    f"--behind-proxy {address!r} is not an IP address or network"
                ) from None
        return addresses

    @field_validator("token", "viewer_token")
    @classmethod
    def _not_blank(cls, value: SecretStr | None) -> SecretStr | None:
        if value is not None and not value.get_secret_value().strip():
            raise ValueError("a token cannot be empty")
        return value

    @field_validator("db_url")
    @classmethod
    def _a_database_url(cls, url: str) -> str:
        if url:
            try:
                database_url(url)
            except DatabaseUrlError as error:
                raise ValueError(f"--db / GYRE_DB_URL: {error}") from None
        return url

    @field_validator("data_dir", "video_dir")
    @classmethod
    def _absolute(cls, path: Path | None) -> Path | None:
        """As the start-up line says it: the same directory from wherever the server started."""
        return None if path is None else path.expanduser().resolve()

    @model_validator(mode="after")
    def _database_in_data_dir(self) -> Settings:
        if not self.db_url:
            self.db_url = f"sqlite:///{self.data_dir / 'gyre.db'}"
        if self.video_dir is None:
            self.video_dir = videos_beside(self.db_url, self.data_dir)
        return self

    @model_validator(mode="after")
    def _access_is_consistent(self) -> Settings:
        if self.no_auth and not is_loopback(self.host):
            raise ValueError(
                f"--no-auth is for loopback only: host {self.host!r} can be reached from other "
                "machines, and without tokens anyone there could move the arm; bind 127.0.0.1 "
                "or give a --token"
            )
        if self.no_auth and (self.token is not None or self.viewer_token is not None):
            raise ValueError("--no-auth and a token exclude each other: give one or the other")
        if (
            self.token is not None
            and self.viewer_token is not None
            and self.token.get_secret_value() == self.viewer_token.get_secret_value()
        ):
            raise ValueError("the viewer token must differ from the operator token")
        smallest_cap = min(self.max_live_clients, self.max_mjpeg_clients)
        if self.operator_reserved_clients >= smallest_cap:
            raise ValueError(
                f"operator_reserved_clients ({self.operator_reserved_clients}) must be below "
                f"max_live_clients and max_mjpeg_clients ({smallest_cap}): viewers need a slot"
            )
        return self

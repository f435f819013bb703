"""The service's settings: one `Settings` read from `GYRE_` environment variables."""

from __future__ import annotations

from pathlib import Path

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict


class Settings(BaseSettings):
    """Where the server listens, which rig it drives, and where it records."""

    model_config = SettingsConfigDict(env_prefix="GYRE_")

    host: str = "127.0.0.1"
    port: int = 8000
    rig: str = Field("sim", description='"sim" or the path of a rig TOML file')
    db_url: str = "sqlite:///./data/gyre.db"
    sim_speed: float = Field(1.0, gt=0, description="simulated rig only; 1 = real time")
    # Simulated rig only; None keeps the rig's one default (app.rig.config.RigConfig).
    seed: int | None = None
    loop_period_s: float | None = Field(None, gt=0)
    record_max_backlog: int = Field(
        500, ge=1, description="records waiting to be written before the rig e-stops"
    )
    record_give_up_s: float = Field(
        10.0, gt=0, description="how long a write may keep failing before the rig e-stops"
    )
    max_body_bytes: int = Field(
        1024 * 1024, ge=1, description="largest request body; more is refused with 413"
    )
    max_live_clients: int = Field(64, ge=1, description="WS /api/live clients at once")
    max_mjpeg_clients: int = Field(16, ge=1, description="camera.mjpg streams at once")
    fit_warm_up: bool = Field(
        True,
        description="start the fit worker and run a small fit at start-up, so that the "
        "first fit does not pay for the process and its imports",
    )
    frontend_dir: Path = Field(
        Path("frontend/dist"), description="built UI, served at / if present"
    )

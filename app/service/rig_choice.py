"""Which rig the server drives, and the name its runs are stored under, from the settings."""

from __future__ import annotations

from pathlib import Path

from app.config import Settings
from app.rig.config import RigConfig, load_rig_config


def rig_config(settings: Settings) -> RigConfig:
    """The rig the settings name: a rig TOML file, or the simulated rig that every experiment
    builds (`RigConfig()`) with only the settings' seed and period, if given, changed."""
    if settings.rig != "sim":
        return load_rig_config(Path(settings.rig))
    config = RigConfig()
    if settings.seed is not None:
        config = config.replace("sim", seed=settings.seed)
    if settings.loop_period_s is not None:
        config = config.replace("loop", period_s=settings.loop_period_s)
    return config


def rig_name(settings: Settings, config: RigConfig) -> str:
    """The rig's name in the database: `--rig-name`, else the rig file's `name` (sim: "sim")."""
    return settings.rig_name or config.name

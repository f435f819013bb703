"""Real servo controllers over pyserial, each with one typed config chosen by its `protocol` name.

`ServoConfig` is what a rig file's [servo] section is: its `protocol` key picks the driver's
config, validated as that driver needs it (as LeRobot picks a motor bus's config by type).
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from hardware.servo.maestro import Maestro, MaestroConfig, ServoCalibration
from hardware.servo.minissc import MiniSSC, MiniSSCConfig
from hardware.servo.serial_port import SerialServoBus, SerialServoConfig

Protocol = Literal["minissc", "maestro"]
ServoConfig = Annotated[MiniSSCConfig | MaestroConfig, Field(discriminator="protocol")]
CONFIGS: dict[str, type[MiniSSCConfig] | type[MaestroConfig]] = {
    "minissc": MiniSSCConfig,
    "maestro": MaestroConfig,
}


def open_servo_bus(config: MiniSSCConfig | MaestroConfig, connect: bool = True) -> SerialServoBus:
    """The driver that matches the config's type, opened unless `connect` is False."""
    if isinstance(config, MaestroConfig):
        return Maestro(config, connect)
    return MiniSSC(config, connect)


__all__ = [
    "CONFIGS",
    "Maestro",
    "MaestroConfig",
    "MiniSSC",
    "MiniSSCConfig",
    "Protocol",
    "SerialServoBus",
    "SerialServoConfig",
    "ServoCalibration",
    "ServoConfig",
    "open_servo_bus",
]

"""Real servo controllers over pyserial, picked by protocol name from the rig config."""

from __future__ import annotations

from typing import Literal

from hardware.servo.maestro import Maestro, MaestroConfig, ServoCalibration
from hardware.servo.minissc import MiniSSC, MiniSSCConfig
from hardware.servo.serial_port import SerialServoBus

Protocol = Literal["minissc", "maestro"]

CONFIGS: dict[str, type[MiniSSCConfig] | type[MaestroConfig]] = {
    "minissc": MiniSSCConfig,
    "maestro": MaestroConfig,
}


def open_servo_bus(config: MiniSSCConfig | MaestroConfig) -> SerialServoBus:
    """Open the driver that matches the config's type."""
    if isinstance(config, MaestroConfig):
        return Maestro(config)
    return MiniSSC(config)


__all__ = [
    "CONFIGS",
    "Maestro",
    "MaestroConfig",
    "MiniSSC",
    "MiniSSCConfig",
    "Protocol",
    "SerialServoBus",
    "ServoCalibration",
    "open_servo_bus",
]

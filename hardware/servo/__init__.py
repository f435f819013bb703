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
    "ServoCalibration",
    "open_servo_bus",
]

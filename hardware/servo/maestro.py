"""Pololu Maestro compact-protocol driver: notch targets become pulse widths in quarter-µs."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Literal

from pydantic import Field, model_validator

from hardware.interfaces import NEUTRAL_NOTCH, DriverFault, Targets
from hardware.servo.serial_port import SerialServoBus, SerialServoConfig

SET_TARGET = 0x84
SET_SPEED = 0x87
SET_ACCELERATION = 0x89
GET_ERRORS = 0xA1
MAX_CHANNEL = 23
MAX_14_BIT = 0x3FFF
Channel = Annotated[int, Field(ge=0, le=MAX_CHANNEL)]

ERROR_NAMES = (
    "serial signal",
    "serial overrun",
    "serial buffer full",
    "serial CRC",
    "serial protocol",
    "serial timeout",
    "script stack",
    "script call stack",
    "script program counter",
)
KNOWN_ERROR_BITS = (1 << len(ERROR_NAMES)) - 1


def encode_14_bit(command: int, channel: int, value: int) -> bytes:
    """A compact-protocol command with a 14-bit argument split low 7 bits, then high 7 bits."""
    if not 0 <= channel <= MAX_CHANNEL:
        raise ValueError(f"Maestro channel must be 0–{MAX_CHANNEL}, got {channel}")
    if not 0 <= value <= MAX_14_BIT:
        raise ValueError(f"Maestro command argument must be 0–{MAX_14_BIT}, got {value}")
    return bytes((command, channel, value & 0x7F, value >> 7))


def describe_errors(error_bits: int) -> list[str]:
    """Names of the errors set in a Get Errors reply, for the rig's status."""
    return [name for bit, name in enumerate(ERROR_NAMES) if error_bits & (1 << bit)]


@dataclass(frozen=True)
class ServoCalibration:
    """Pulse width of one servo as a function of notches: neutral_us + (notch − 127)·us_per_notch.

    The default 2000/254 µs per notch maps notches 0–254 onto 500–2500 µs, the pulse range of a
    Mini SSC II in its 180° mode, so a rig moves the same on either controller and one notch stays
    180/254°. The Maestro clamps to each channel's saved min/max (factory 992–2000 µs), which
    the default joint limits (67–187 → 1028–1972 µs) fit inside; widen them for wider limits.
    """

    neutral_us: float = 1500.0
    us_per_notch: float = 2000.0 / 254.0

    def __post_init__(self) -> None:
        if self.us_per_notch <= 0:
            raise ValueError(f"us_per_notch must be positive, got {self.us_per_notch}")

    def quarter_us(self, notches: int) -> int:
        """The Maestro target for a notch position; zero (pulses off) is never produced."""
        target = round(4.0 * (self.neutral_us + (notches - NEUTRAL_NOTCH) * self.us_per_notch))
        if not 1 <= target <= MAX_14_BIT:
            raise ValueError(f"notch {notches} maps to {target / 4} µs, outside the Maestro range")
        return target


class MaestroConfig(SerialServoConfig):
    """A Maestro rig; each joint's pulse width is neutral_us + (notch − 127)·us_per_notch (see
    ServoCalibration). Speed and acceleration are left as saved on the device when None; 0 means
    unlimited; units are the Maestro's (0.25 µs per 10 ms, and per 10 ms per 80 ms)."""

    protocol: Literal["maestro"] = "maestro"
    channels: tuple[Channel, Channel] = (0, 1)
    neutral_us: tuple[float, float] = (ServoCalibration.neutral_us, ServoCalibration.neutral_us)
    us_per_notch: tuple[float, float] = (
        ServoCalibration.us_per_notch,
        ServoCalibration.us_per_notch,
    )
    speed_quarter_us_per_10ms: int | None = Field(None, ge=0, le=MAX_14_BIT)
    acceleration_quarter_us_per_10ms_per_80ms: int | None = Field(None, ge=0, le=255)

    @model_validator(mode="after")
    def _limits_within_the_maestro_range(self) -> MaestroConfig:
        for joint, calibration in enumerate(self.calibration):
            calibration.quarter_us(self.lower_notches[joint])
            calibration.quarter_us(self.upper_notches[joint])
        return self

    @property
    def calibration(self) -> tuple[ServoCalibration, ServoCalibration]:
        first, second = (
            ServoCalibration(n, u) for n, u in zip(self.neutral_us, self.us_per_notch, strict=True)
        )
        return first, second


class Maestro(SerialServoBus):
    """Two joints on a Pololu Maestro (USB command port or TTL serial), compact protocol."""

    config: MaestroConfig
    _latched: tuple[str, ...] = ()

    def _encode(self, targets: Targets) -> bytes:
        return b"".join(
            encode_14_bit(SET_TARGET, channel, calibration.quarter_us(target))
            for channel, calibration, target in zip(
                self.channels, self.config.calibration, targets, strict=True
            )
        )

    def _configure(self) -> None:
        """Ask for the errors first: a port where no Maestro answers faults here, at open, not
        after every command went nowhere. Then the speed and acceleration, if set."""
        self._latched = self._read_errors()
        settings = (
            (SET_SPEED, self.config.speed_quarter_us_per_10ms),
            (SET_ACCELERATION, self.config.acceleration_quarter_us_per_10ms_per_80ms),
        )
        packet = b"".join(
            encode_14_bit(command, channel, value)
            for command, value in settings
            if value is not None
            for channel in self.channels
        )
        if packet:
            self._link.write(packet)

    def release(self) -> None:
        """Target 0 on both channels: the Maestro stops sending pulses and the servos go limp,
        until the next `write` (after an e-stop's reset)."""
        packet = b"".join(encode_14_bit(SET_TARGET, channel, 0) for channel in self.channels)
        with self._lock:
            self._link.write(packet)
            self.last_packet = packet
            self.last_targets = None

    def _read_errors(self) -> tuple[str, ...]:
        """The error register (reading it clears it), named; DriverFault if no Maestro answers."""
        port = self.config.port
        try:
            reply = self._link.query(bytes((GET_ERRORS,)), 2)
        except DriverFault as fault:
            raise DriverFault(f"no Maestro answers Get Errors: {fault}") from fault
        bits = int.from_bytes(reply, "little")
        if bits & ~KNOWN_ERROR_BITS:
            self._link.close()
            raise DriverFault(
                f"servo port {port} answered Get Errors with {reply.hex(' ')}: not a Maestro"
            )
        return tuple(f"Maestro error: {name}" for name in describe_errors(bits))

    def controller_errors(self) -> list[str]:
        """The errors the Maestro had latched when it was last opened, once."""
        with self._lock:
            latched, self._latched = self._latched, ()
        return list(latched)

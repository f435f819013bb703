"""Mini SSC II protocol driver (also a Pololu Maestro in Mini SSC mode): 0xFF, channel, 0–254."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, field_validator, model_validator

from hardware.interfaces import Targets
from hardware.servo.serial_port import SerialServoBus, SerialServoConfig

SYNC_BYTE = 0xFF
MAX_POSITION = 254


def encode_move(channel_byte: int, position_notches: int) -> bytes:
    """One Mini SSC move; the position is the notch itself (127 = neutral)."""
    if not 0 <= channel_byte < SYNC_BYTE:
        raise ValueError(f"Mini SSC channel byte must be 0–254, got {channel_byte}")
    if not 0 <= position_notches <= MAX_POSITION:
        raise ValueError(f"Mini SSC position must be 0–254 notches, got {position_notches}")
    return bytes((SYNC_BYTE, channel_byte, position_notches))


class MiniSSCConfig(SerialServoConfig):
    """A Mini SSC rig. `channel_offset` is the board's range jumper (8 for channels 8–15) or the
    Maestro's "Mini SSC offset" setting; it is added to each channel on the wire."""

    protocol: Literal["minissc"] = "minissc"
    channel_offset: int = Field(0, ge=0, le=254)

    @field_validator("estop")
    @classmethod
    def _cannot_release(cls, estop: str) -> str:
        if estop == "release":
            raise ValueError(
                "the Mini SSC cannot release its servos (it has no command that stops the "
                'pulses); use estop = "hold", or a Maestro'
            )
        return estop

    @model_validator(mode="after")
    def _channels_fit_a_byte(self) -> MiniSSCConfig:
        for channel in self.channels:
            if not 0 <= channel + self.channel_offset < SYNC_BYTE:
                raise ValueError(f"channel {channel} + offset {self.channel_offset} exceeds 254")
        return self


class MiniSSC(SerialServoBus):
    """Two joints on a Mini SSC-compatible controller; notches go on the wire unchanged.

    The protocol has no reply, so nothing confirms that a controller listens: unverified."""

    config: MiniSSCConfig
    verified = False

    def _encode(self, targets: Targets) -> bytes:
        return b"".join(
            encode_move(channel + self.config.channel_offset, target)
            for channel, target in zip(self.channels, targets, strict=True)
        )

"""The serial plumbing both servo controllers share: a device path, timeouts, faults, reconnect."""

from __future__ import annotations

import logging
import termios
import time
from abc import abstractmethod
from dataclasses import dataclass
from typing import Annotated, Literal, NoReturn
from urllib.parse import urlsplit

import serial
from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    ValidationInfo,
    field_validator,
    model_validator,
)
from serial.serialposix import Serial as PosixSerial

from hardware.interfaces import DriverFault, JointLimits, ServoBus, Targets

log = logging.getLogger(__name__)

# What a vanished device raises: pyserial's own error, the OS's, and termios' (tcdrain on a
# closed pseudo-terminal raises termios.error, which is not an OSError).
PORT_ERRORS = (serial.SerialException, OSError, termios.error)
DRAIN_POLL_S = 0.001  # a 6-byte packet takes 6 ms to leave at 9600 baud


@dataclass(frozen=True)
class SerialConfig:
    """Where and how to reach a controller; `port` is a device path, or a pyserial URL that
    `SerialServoConfig` allowed."""

    port: str
    baud: int = 9600
    write_timeout_s: float = 0.2
    read_timeout_s: float = 0.2


Notch = Annotated[int, Field(ge=0, le=254)]
# The rates a serial port and both controllers agree on (the Maestro's TTL port takes 300–200 000
# bps, its USB command port ignores the rate, the Mini SSC II takes 2400 or 9600).
STANDARD_BAUDS = (300, 600, 1200, 2400, 4800, 9600, 14400, 19200, 38400, 57600, 115200)
# pyserial URLs a rig file may opt into: a loopback for a bench check, and a serial port shared
# over the network by an RFC 2217 server. Every other handler reaches further than a servo
# port should: spy:// writes files, socket:// opens any connection, hwgrep:// picks a device.
URL_SCHEMES = ("loop", "rfc2217")


def _standard_baud(baud: int) -> int:
    if baud not in STANDARD_BAUDS:
        raise ValueError(
            f"{baud} is not a standard rate: one of {', '.join(map(str, STANDARD_BAUDS))}"
        )
    return baud


def check_port(port: str, allow_url: bool) -> str:
    """A device path (/dev/ttyUSB0), or with `allow_url` loop:// or rfc2217://HOST:PORT only."""
    if "://" not in port:
        if not port.startswith("/"):
            raise ValueError(f"{port!r} is not a device path such as /dev/ttyUSB0")
        return port
    if not allow_url:
        raise ValueError(
            f"{port!r} is a pyserial URL, not a device path; set allow_port_url = true to use "
            "loop:// or rfc2217://HOST:PORT"
        )
    url = urlsplit(port)
    if url.scheme not in URL_SCHEMES or url.query or url.fragment or url.path not in ("", "/"):
        raise ValueError(f"{port!r}: only loop:// and rfc2217://HOST:PORT, without options")
    if url.scheme == "loop":
        if url.netloc:
            raise ValueError(f"{port!r}: loop:// takes no host")
        return port
    try:
        port_number = url.port
    except ValueError:
        port_number = None
    if not url.hostname or url.username or port_number is None:
        raise ValueError(f"{port!r}: an rfc2217 URL names its host and port: rfc2217://HOST:PORT")
    return port


class SerialServoConfig(BaseModel):
    """What every serial servo controller needs; each driver's config adds its own keys and a
    `protocol` name, and is the rig file's [servo] section as it stands (see app.rig.config)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    # Declared before `port`, whose check reads it.
    allow_port_url: bool = False  # true: `port` may be loop:// or rfc2217://HOST:PORT
    port: str  # a device path: /dev/ttyUSB0, /dev/ttyACM0
    baud: Annotated[int, AfterValidator(_standard_baud)] = 9600
    channels: tuple[Annotated[int, Field(ge=0)], Annotated[int, Field(ge=0)]] = (0, 1)
    lower_notches: tuple[Notch, Notch] = JointLimits().lower_notches
    upper_notches: tuple[Notch, Notch] = JointLimits().upper_notches
    # A write or a query blocks a tick at most this long (on rfc2217://, pyserial's network
    # timeouts bound a write instead: a few seconds).
    write_timeout_s: float = Field(0.2, gt=0, le=1.0)
    read_timeout_s: float = Field(0.2, gt=0, le=1.0)
    # What an e-stop does: "hold" keeps driving the last target; "release" stops the pulses
    # (the servos go limp) where the controller can (ServoBus.release).
    estop: Literal["hold", "release"] = "hold"

    @field_validator("port")
    @classmethod
    def _a_device_unless_urls_are_allowed(cls, port: str, info: ValidationInfo) -> str:
        return check_port(port, info.data.get("allow_port_url", False))

    @field_validator("channels")
    @classmethod
    def _distinct(cls, channels: tuple[int, int]) -> tuple[int, int]:
        if channels[0] == channels[1]:
            raise ValueError(f"the two joints need two channels, got {list(channels)}")
        return channels

    @model_validator(mode="after")
    def _limits_ordered(self) -> SerialServoConfig:
        self.limits  # noqa: B018 — JointLimits refuses lower > upper
        return self

    @property
    def limits(self) -> JointLimits:
        return JointLimits(self.lower_notches, self.upper_notches)

    @property
    def serial(self) -> SerialConfig:
        return SerialConfig(self.port, self.baud, self.write_timeout_s, self.read_timeout_s)


class SerialLink:
    """A pyserial port whose every failure becomes a DriverFault, and which can be re-opened."""

    def __init__(self, config: SerialConfig) -> None:
        self.config = config
        self._port: serial.SerialBase | None = None

    @property
    def is_open(self) -> bool:
        return self._port is not None

    def open(self) -> None:
        """(Re-)open the port; a missing device raises DriverFault rather than SerialException."""
        self.close()
        # pyserial's RFC 2217 client refuses a write timeout: its socket's own bounds a write.
        remote = self.config.port.startswith("rfc2217://")
        try:
            self._port = serial.serial_for_url(
                self.config.port,
                baudrate=self.config.baud,
                timeout=self.config.read_timeout_s,
                write_timeout=None if remote else self.config.write_timeout_s,
                # flock: a second process on the port (`gyre jog` beside the server) would
                # interleave its packets with this one's, driving the arm from both.
                exclusive=True,
            )
        except (*PORT_ERRORS, ValueError) as exc:
            raise DriverFault(f"cannot open servo port {self.config.port}: {exc}") from exc

    def write(self, packet: bytes) -> None:
        """Send the whole packet and wait until it has left, or fault; after a fault the port
        stays closed until `open`."""
        port = self._require_open()
        try:
            written = port.write(packet)
            self._drain(port)
        except PORT_ERRORS as exc:
            self._fail(f"write failed: {exc}")
        if written is not None and written != len(packet):
            self._fail(f"short write: {written} of {len(packet)} bytes")

    def _drain(self, port: serial.SerialBase) -> None:
        """What `flush` does on a device, within the write timeout: flush's tcdrain has no
        timeout, and a USB adapter that stops taking bytes would hold it, and the tick, for
        ever. (loop:// and rfc2217:// have no device buffer to wait for.)"""
        if not isinstance(port, PosixSerial):
            return
        deadline = time.monotonic() + self.config.write_timeout_s
        while port.out_waiting:
            if time.monotonic() > deadline:
                self._fail(f"the device took no bytes for {self.config.write_timeout_s} s")
            time.sleep(DRAIN_POLL_S)

    def query(self, request: bytes, reply_size: int) -> bytes:
        """Send a request and read exactly `reply_size` bytes, dropping any stale input first."""
        port = self._require_open()
        try:
            port.reset_input_buffer()
        except PORT_ERRORS as exc:
            self._fail(f"reset failed: {exc}")
        self.write(request)
        try:
            reply = port.read(reply_size)
        except PORT_ERRORS as exc:
            self._fail(f"read failed: {exc}")
        if len(reply) != reply_size:
            self._fail(
                f"no reply: got {len(reply)} of {reply_size} bytes "
                f"within {self.config.read_timeout_s} s"
            )
        return reply

    def close(self) -> None:
        if self._port is None:
            return
        try:
            self._port.close()
        except PORT_ERRORS as exc:
            log.debug("closing %s: %s", self.config.port, exc)
        self._port = None

    def _require_open(self) -> serial.SerialBase:
        if self._port is None:
            raise DriverFault(f"servo port {self.config.port} is closed after a fault; reconnect")
        return self._port

    def _fail(self, reason: str) -> NoReturn:
        self.close()
        raise DriverFault(f"servo port {self.config.port}: {reason}")


class SerialServoBus(ServoBus):
    """A ServoBus on a SerialLink: subclasses only encode clamped targets into bytes.

    `connect=False` builds the bus closed (every write faults) until `reconnect`, so that a
    server can start with the port unplugged and hold in e-stop instead of refusing to start.
    """

    def __init__(self, config: SerialServoConfig, connect: bool = True) -> None:
        super().__init__(config.limits)
        self.config = config
        self.channels: tuple[int, int] = config.channels
        self.last_packet = b""
        self._link = SerialLink(config.serial)
        if connect:
            self.reconnect()

    @abstractmethod
    def _encode(self, targets: Targets) -> bytes:
        """The bytes that move both joints to already-clamped targets (notches)."""

    def _configure(self) -> None:
        """Send whatever settings the controller needs after each (re-)open."""

    def _send(self, targets: Targets) -> None:
        packet = self._encode(targets)
        self._link.write(packet)
        self.last_packet = packet

    def reconnect(self) -> None:
        with self._lock:
            self._link.open()
            self._configure()

    def close(self) -> None:
        with self._lock:
            self._link.close()

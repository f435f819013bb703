"""A servo controller on a pseudo-terminal that decodes Mini SSC and Maestro compact commands."""

from __future__ import annotations

import os
import select
import threading
import tty
from dataclasses import dataclass
from pathlib import Path

from tests.waiting import PATIENCE_S


@dataclass(frozen=True)
class Move:
    """One decoded command: Mini SSC moves carry notches, Maestro commands their 14-bit value."""

    command: str
    channel: int
    value: int


class ServoEmulator:
    """Answers like a controller at a stable symlink, so a test can unplug and re-plug it."""

    def __init__(self, link_path: Path, error_bits: int = 0) -> None:
        self.link_path = link_path
        self.error_bits = error_bits
        self.answers_queries = True
        self.received = bytearray()
        self.moves: list[Move] = []
        self.positions_quarter_us: dict[int, int] = {}
        self._pending = bytearray()
        self._changed = threading.Condition()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._master_fd = -1
        self._slave_fd = -1
        self._idle_polls = 0  # polls of the port that found nothing to read
        self.plug_in()

    def plug_in(self) -> None:
        """Start a fresh pseudo-terminal and point the symlink at it (pty names change)."""
        self._master_fd, self._slave_fd = os.openpty()
        tty.setraw(self._master_fd)
        tty.setraw(self._slave_fd)
        staging = self.link_path.with_suffix(".new")
        staging.unlink(missing_ok=True)
        staging.symlink_to(os.ttyname(self._slave_fd))
        staging.replace(self.link_path)
        self._stop.clear()
        self._thread = threading.Thread(target=self._serve, name="servo-emulator", daemon=True)
        self._thread.start()

    def unplug(self) -> None:
        """Close the pseudo-terminal and remove its name, as a USB adapter pulled out mid-run
        vanishes (a dangling link could meet another process's pty of the same number)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=PATIENCE_S)
        self.link_path.unlink(missing_ok=True)
        for fd in (self._master_fd, self._slave_fd):
            if fd >= 0:
                os.close(fd)
        self._master_fd = self._slave_fd = -1

    def wait_for_bytes(self, count: int, timeout_s: float = PATIENCE_S) -> bytes:
        """Block until at least `count` bytes have arrived in total; return everything so far."""
        with self._changed:
            self._changed.wait_for(lambda: len(self.received) >= count, timeout_s)
            return bytes(self.received)

    def wait_until_drained(self) -> None:
        """Block until every byte written to the port before this call is received and decoded:
        until the emulator next finds nothing to read."""
        with self._changed:
            seen = self._idle_polls
            if not self._changed.wait_for(lambda: self._idle_polls > seen, PATIENCE_S):
                raise TimeoutError(f"the emulator did not drain its port within {PATIENCE_S} s")

    def _serve(self) -> None:
        while not self._stop.is_set():
            ready, _, _ = select.select([self._master_fd], [], [], 0.02)
            if not ready:
                with self._changed:
                    self._idle_polls += 1
                    self._changed.notify_all()
                continue
            try:
                chunk = os.read(self._master_fd, 1024)
            except OSError:
                continue
            with self._changed:
                self.received += chunk
                self._pending += chunk
                self._decode()
                self._changed.notify_all()

    def _decode(self) -> None:
        while self._pending:
            command = self._pending[0]
            size = {0xFF: 3, 0x84: 4, 0x87: 4, 0x89: 4, 0x90: 2, 0xA1: 1}.get(command)
            if size is None:
                raise AssertionError(f"emulator got an unknown command byte {command:#04x}")
            if len(self._pending) < size:
                return
            packet, self._pending = bytes(self._pending[:size]), self._pending[size:]
            self._execute(packet)

    def _execute(self, packet: bytes) -> None:
        command = packet[0]
        if command == 0xFF:
            self.moves.append(Move("minissc", packet[1], packet[2]))
        elif command in (0x84, 0x87, 0x89):
            value = packet[2] | packet[3] << 7
            name = {0x84: "target", 0x87: "speed", 0x89: "acceleration"}[command]
            self.moves.append(Move(name, packet[1], value))
            if command == 0x84:
                self.positions_quarter_us[packet[1]] = value
        elif not self.answers_queries:
            return
        elif command == 0x90:
            position = self.positions_quarter_us.get(packet[1], 0)
            os.write(self._master_fd, position.to_bytes(2, "little"))
        else:
            os.write(self._master_fd, self.error_bits.to_bytes(2, "little"))

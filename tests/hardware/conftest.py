"""A servo-controller emulator on a pseudo-terminal, for every hardware test that needs one."""

from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.hardware.servo_emulator import ServoEmulator


@pytest.fixture
def emulator(tmp_path: Path) -> Iterator[ServoEmulator]:
    device = ServoEmulator(tmp_path / "ttyGYRE")
    yield device
    device.unplug()

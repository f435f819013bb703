"""`jog` over an emulated controller: the exact bytes sent, returned, and printed."""

from __future__ import annotations

from pathlib import Path

import pytest
import typer
from typer.testing import CliRunner

from app.commands.jog import jog, jog_command
from hardware.interfaces import JointLimits
from tests.hardware.servo_emulator import ServoEmulator


@pytest.fixture
def cli() -> typer.Typer:
    app = typer.Typer()
    app.command()(jog_command)
    return app


def test_jog_minissc_returns_the_bytes_sent(emulator: ServoEmulator) -> None:
    sent = jog(str(emulator.link_path), "minissc", (127, 150), channels=(3, 4))
    assert sent == bytes.fromhex("ff 03 7f ff 04 96")
    assert emulator.wait_for_bytes(6) == sent


def test_jog_maestro_clamps_to_the_limits(emulator: ServoEmulator) -> None:
    limits = JointLimits(lower_notches=(0, 0), upper_notches=(254, 127))
    sent = jog(str(emulator.link_path), "maestro", (0, 254), limits=limits)
    assert sent == bytes.fromhex("84 00 50 0f 84 01 70 2e")
    assert emulator.wait_for_bytes(9) == bytes((0xA1,)) + sent  # Get Errors first, at open


def test_jog_command_prints_hex(emulator: ServoEmulator, cli: typer.Typer) -> None:
    args = ["--port", str(emulator.link_path), "--protocol", "minissc", "--targets", "127,250"]
    result = CliRunner().invoke(cli, args)
    assert result.exit_code == 0, result.output
    assert result.stdout.strip() == "ff 00 7f ff 01 bb"
    assert "clamped to (127, 187)" in result.stderr
    assert emulator.wait_for_bytes(6) == bytes.fromhex("ff 00 7f ff 01 bb")


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--protocol", "minissc", "--targets", "127"], "--targets"),
        (["--protocol", "minissc", "--targets", "1,x"], "--targets"),
        (["--protocol", "dynamixel", "--targets", "127,127"], "--protocol"),
        (["--protocol", "maestro", "--targets", "127,127", "--channels", "0,99"], "channel"),
    ],
)
def test_jog_command_rejects_bad_input(
    emulator: ServoEmulator, cli: typer.Typer, args: list[str], message: str
) -> None:
    result = CliRunner().invoke(cli, ["--port", str(emulator.link_path), *args])
    assert result.exit_code != 0
    assert message in result.output
    assert emulator.wait_for_bytes(1, timeout_s=0.1) == b""


def test_jog_command_reports_a_missing_port(cli: typer.Typer, tmp_path: Path) -> None:
    args = ["--port", str(tmp_path / "absent"), "--protocol", "maestro", "--targets", "127,127"]
    result = CliRunner().invoke(cli, args)
    assert result.exit_code == 1
    assert "cannot open servo port" in result.stderr


def test_jog_command_refuses_a_pyserial_url_in_one_line(cli: typer.Typer, tmp_path: Path) -> None:
    written = tmp_path / "written"
    port = f"spy:///dev/null?file={written}"
    args = ["--port", port, "--protocol", "minissc", "--targets", "127,127"]
    result = CliRunner().invoke(cli, args)
    assert result.exit_code == 1
    assert result.stderr.count("\n") == 1 and "port: " in result.stderr
    assert "not a device path" in result.stderr and not written.exists()

"""`jog` over an emulated controller: the exact bytes sent, returned, and printed."""

from __future__ import annotations

from pathlib import Path

import pytest
import typer
from typer.testing import CliRunner

from app.commands.jog import bench_config, jog, jog_command
from hardware.interfaces import JointLimits
from tests.hardware.servo_emulator import ServoEmulator


@pytest.fixture
def cli() -> typer.Typer:
    app = typer.Typer()
    app.command()(jog_command)
    return app


def test_jog_minissc_returns_the_bytes_sent(emulator: ServoEmulator) -> None:
    sent = jog(bench_config(str(emulator.link_path), "minissc", channels=(3, 4)), (127, 150))
    assert sent == bytes.fromhex("ff 03 7f ff 04 96")
    assert emulator.wait_for_bytes(6) == sent


def test_jog_maestro_clamps_to_the_limits(emulator: ServoEmulator) -> None:
    limits = JointLimits(lower_notches=(0, 0), upper_notches=(254, 127))
    sent = jog(bench_config(str(emulator.link_path), "maestro", limits=limits), (0, 254))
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


def test_jog_on_a_rig_file_keeps_its_joint_limits(
    emulator: ServoEmulator, cli: typer.Typer, tmp_path: Path
) -> None:
    """Not the default ones: a rig whose limits keep the arm off a mechanical stop."""
    rig = tmp_path / "rig.toml"
    rig.write_text(
        'name = "bench"\nkind = "real"\n[camera]\nsource = 0\n'
        f'[servo]\nprotocol = "minissc"\nport = "{emulator.link_path}"\n'
        "lower_notches = [100, 90]\nupper_notches = [150, 170]\n"
    )
    result = CliRunner().invoke(cli, ["--rig", str(rig), "--targets", "127,250"])
    assert result.exit_code == 0, result.output
    assert "clamped to (127, 170)" in result.stderr
    assert emulator.wait_for_bytes(6) == bytes.fromhex("ff 00 7f ff 01 aa")


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--targets", "127,127"], "give a rig file, or --port and --protocol"),
        (["--rig", "RIG", "--port", "/dev/ttyX", "--targets", "127,127"], "not both"),
        (["--rig", "SIM", "--targets", "127,127"], "is a simulated rig"),
    ],
)
def test_jog_needs_a_real_rig_file_or_a_port(
    cli: typer.Typer, tmp_path: Path, args: list[str], message: str
) -> None:
    (tmp_path / "sim.toml").write_text('kind = "sim"\n')
    paths = {"RIG": str(tmp_path / "sim.toml"), "SIM": str(tmp_path / "sim.toml")}
    result = CliRunner().invoke(cli, [paths.get(a, a) for a in args], env={"COLUMNS": "200"})
    assert result.exit_code != 0 and message in result.output

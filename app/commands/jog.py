"""`gyre jog`: move both joints once on a real controller and show the bytes that went out."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from pydantic import ValidationError

from app.commands.options import parse_pair
from app.rig.config import RigConfigError, load_rig_config
from hardware.interfaces import DriverFault, JointLimits, Targets
from hardware.servo import CONFIGS, Protocol, ServoConfig, open_servo_bus


def jog(config: ServoConfig, targets: Targets) -> bytes:
    """Send one move of both joints (clamped to the config's limits) and return the bytes."""
    bus = open_servo_bus(config)
    try:
        bus.write(targets)
        return bus.last_packet
    finally:
        bus.close()


def bench_config(
    port: str,
    protocol: Protocol,
    channels: tuple[int, int] = (0, 1),
    baud: int = 9600,
    limits: JointLimits | None = None,
) -> ServoConfig:
    """A controller on the bench, before it has a rig file: the default limits unless given."""
    limits = limits or JointLimits()
    return CONFIGS[protocol](
        port=port,
        baud=baud,
        channels=channels,
        lower_notches=limits.lower_notches,
        upper_notches=limits.upper_notches,
    )


def rig_servo_config(path: Path) -> ServoConfig:
    """A real rig file's [servo] section: its port, channels, limits and calibration."""
    config = load_rig_config(path)
    if config.kind != "real":
        raise typer.BadParameter(
            f"{path} is a simulated rig; jog moves a real one", param_hint="--rig"
        )
    return config.servo


def jog_command(
    targets: Annotated[str, typer.Option(help="Joint targets J1,J2 in notches (127 = neutral).")],
    rig: Annotated[
        Path | None,
        typer.Option(help="A real rig's file: its [servo] section and joint limits are used."),
    ] = None,
    port: Annotated[
        str | None, typer.Option(help="Without --rig: the controller's device, /dev/ttyUSB0.")
    ] = None,
    protocol: Annotated[Protocol | None, typer.Option(help="Without --rig: its protocol.")] = None,
    channels: Annotated[str, typer.Option(help="Without --rig: channels C1,C2.")] = "0,1",
    baud: Annotated[int, typer.Option(help="Without --rig: baud rate.")] = 9600,
) -> None:
    """Move both joints once and print the bytes sent in hex: within the rig file's joint limits
    with --rig, else (a controller on the bench) within the default ones."""
    target_pair = parse_pair(targets, "--targets", int)
    try:
        config = _config(rig, port, protocol, parse_pair(channels, "--channels", int), baud)
        safe, clamped = config.limits.clamp(target_pair)
        sent = jog(config, target_pair)
    except ValidationError as exc:
        problems = "; ".join(f"{'.'.join(map(str, e['loc']))}: {e['msg']}" for e in exc.errors())
        typer.echo(f"jog failed: {problems}", err=True)
        raise typer.Exit(code=1) from exc
    except (DriverFault, RigConfigError) as exc:
        typer.echo(f"jog failed: {exc}", err=True)
        raise typer.Exit(code=1) from exc
    if clamped:
        typer.echo(f"targets {target_pair} clamped to {safe} by the joint limits", err=True)
    typer.echo(sent.hex(" "))


def _config(
    rig: Path | None,
    port: str | None,
    protocol: Protocol | None,
    channels: tuple[int, int],
    baud: int,
) -> ServoConfig:
    if rig is not None:
        if port is not None or protocol is not None:
            raise typer.BadParameter(
                "give --rig or --port and --protocol, not both", param_hint="--rig"
            )
        return rig_servo_config(rig)
    if port is None or protocol is None:
        raise typer.BadParameter("give a rig file, or --port and --protocol", param_hint="--rig")
    return bench_config(port, protocol, channels, baud)

"""`gyre jog`: move both joints once on a real controller and show the bytes that went out."""

from __future__ import annotations

from typing import Annotated

import typer
from pydantic import ValidationError

from app.commands.options import parse_pair
from hardware.interfaces import DriverFault, JointLimits, Targets
from hardware.servo import CONFIGS, Protocol, open_servo_bus


def jog(
    port: str,
    protocol: Protocol,
    targets: Targets,
    channels: tuple[int, int] = (0, 1),
    baud: int = 9600,
    limits: JointLimits | None = None,
) -> bytes:
    """Send one move of both joints (clamped to the limits) and return the bytes sent."""
    limits = limits or JointLimits()
    config = CONFIGS[protocol](
        port=port,
        baud=baud,
        channels=channels,
        lower_notches=limits.lower_notches,
        upper_notches=limits.upper_notches,
    )
    bus = open_servo_bus(config)
    try:
        bus.write(targets)
        return bus.last_packet
    finally:
        bus.close()


def jog_command(
    port: Annotated[str, typer.Option(help="The controller's serial device: /dev/ttyUSB0.")],
    protocol: Annotated[Protocol, typer.Option(help="Controller protocol.")],
    targets: Annotated[str, typer.Option(help="Joint targets J1,J2 in notches (127 = neutral).")],
    channels: Annotated[str, typer.Option(help="Controller channels C1,C2 of the joints.")] = "0,1",
    baud: Annotated[int, typer.Option(help="Baud rate.")] = 9600,
) -> None:
    """Move both joints once, within the default joint limits, and print the bytes sent in hex."""
    target_pair = parse_pair(targets, "--targets", int)
    channel_pair = parse_pair(channels, "--channels", int)
    limits = JointLimits()
    safe, clamped = limits.clamp(target_pair)
    try:
        sent = jog(port, protocol, target_pair, channel_pair, baud, limits)
    except ValidationError as exc:
        problems = "; ".join(f"{'.'.join(map(str, e['loc']))}: {e['msg']}" for e in exc.errors())
        typer.echo(f"jog failed: {problems}", err=True)
        raise typer.Exit(code=1) from exc
    except (DriverFault, ValueError) as exc:
        typer.echo(f"jog failed: {exc}", err=True)
        raise typer.Exit(code=1) from exc
    if clamped:
        typer.echo(f"targets {target_pair} clamped to {safe} by the joint limits", err=True)
    typer.echo(sent.hex(" "))

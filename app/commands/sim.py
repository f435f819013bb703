"""`gyre sim`: run the simulated rig through a plan from rest and print each revolution."""

from __future__ import annotations

import itertools
import json
from pathlib import Path
from typing import Annotated

import cv2
import typer

from app.commands.options import parse_pair
from app.control.actions import A1_AMPLITUDES_NOTCHES
from app.control.events import FrameEvent, LoopEvent
from app.control.programs import ScheduleProgram
from app.control.schedules import parse_plan
from app.rig.config import RigConfig, RigConfigError
from app.rig.simulate import Recording, sim_session


def frame_json(frame: FrameEvent) -> dict:
    d = frame.detection
    return {
        "t": round(frame.t_s, 6),
        "h": d.h_px,
        "ball": list(d.ball_px) if d.ball_px else None,
        "patch": list(d.patch_px) if d.patch_px else None,
        "ok": d.ok,
        "targets": list(frame.targets),
    }


def recording_json(recording: Recording) -> dict:
    revolutions = [
        {
            "index": r.index,
            "action": r.action,
            "h_bar": r.features.h_bar if r.features.valid else None,
            "valid": r.features.valid,
        }
        for r in recording.revolutions
    ]
    return {"revolutions": revolutions, "frames": [frame_json(f) for f in recording.frames]}


def sim(
    plan: Annotated[str, typer.Option(help='Actions per revolution, e.g. "a1*20,a0*15".')] = (
        "a1*20,a0*15"
    ),
    seed: Annotated[int, typer.Option(help="Seed of the disturbances and the sensor noise.")] = 0,
    amplitudes: Annotated[
        str | None, typer.Option(help="a1's joint amplitudes in notches, as A1,A2.")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON document.")] = False,
    save_frames: Annotated[
        Path | None, typer.Option(help="Write every frame as DIR/frame_00000.png.")
    ] = None,
) -> None:
    """Run the simulated rig through a plan from rest; one line per revolution."""
    a1_amplitudes = parse_pair(amplitudes, "--amplitudes") if amplitudes else A1_AMPLITUDES_NOTCHES
    try:
        actions = parse_plan(plan, ("a0", "a1"))
    except ValueError as error:
        raise typer.BadParameter(str(error), param_hint="--plan") from None
    try:  # within the joint limits, as in a rig file
        config = RigConfig().replace("actions", a1_amplitudes_notches=a1_amplitudes)
    except RigConfigError as error:
        raise typer.BadParameter(str(error), param_hint="--amplitudes") from None
    session = sim_session(seed=seed, config=config)
    if save_frames is not None:
        save_frames.mkdir(parents=True, exist_ok=True)
        saved = itertools.count()

        def save(event: LoopEvent) -> None:
            if isinstance(event, FrameEvent) and event.program is not None:
                path = save_frames / f"frame_{next(saved):05d}.png"
                cv2.imwrite(str(path), session.loop.last_frame.image)

        session.loop.subscribe(save)
    session.run(ScheduleProgram(actions, label=plan))
    recording = session.recording
    if as_json:
        typer.echo(json.dumps(recording_json(recording)))
        return
    for r in recording.revolutions:
        h_bar = f"{r.features.h_bar:7.2f}" if r.features.valid else "      -"
        typer.echo(
            f"{r.index:4d}  {r.action}  H̄ {h_bar}  {'valid' if r.features.valid else 'invalid'}"
        )

"""The simulated rig behind the same driver interfaces as the real one: servo bus and camera."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hardware.interfaces import Camera, Frame, JointLimits, ServoBus, Targets
from hardware.sim.camera import SceneStyle, SimCameraRenderer
from hardware.sim.params import SimParams
from hardware.sim.projection import (
    CAMERA_HEIGHT_M,
    DEFAULT_FOCAL_PX,
    DEFAULT_HEIGHT_PX,
    DEFAULT_WIDTH_PX,
    PinholeCamera,
)
from hardware.sim.world import SimWorld


class SimServoBus(ServoBus):
    """Hands clamped notch targets to the simulated servos."""

    def __init__(self, world: SimWorld, limits: JointLimits) -> None:
        super().__init__(limits)
        self._world = world

    def _send(self, targets: Targets) -> None:
        self._world.set_targets(targets)


class SimCamera(Camera):
    """Renders the world as it is now; each read is a new frame of the current state."""

    def __init__(self, world: SimWorld, renderer: SimCameraRenderer) -> None:
        self._world = world
        self.renderer = renderer
        self._index = 0

    def read_latest(self) -> Frame:
        frame = Frame(self.renderer.render(self._world.pose()), self._world.time_s, self._index)
        self._index += 1
        return frame


@dataclass(frozen=True)
class SimCameraSettings:
    """Resolution and focal length of the simulated camera (height fixed by the paper)."""

    width_px: int = DEFAULT_WIDTH_PX
    height_px: int = DEFAULT_HEIGHT_PX
    focal_px: float = DEFAULT_FOCAL_PX
    style: SceneStyle = field(default_factory=SceneStyle)


@dataclass
class SimRig:
    """A world and its two drivers; `advance` is what a simulated clock calls each tick."""

    world: SimWorld
    servo: SimServoBus
    camera: SimCamera
    pinhole: PinholeCamera

    def advance(self, duration_s: float) -> None:
        self.world.advance(duration_s)


def build_sim_rig(
    seed: int = 0,
    params: SimParams | None = None,
    camera: SimCameraSettings | None = None,
    limits: JointLimits | None = None,
) -> SimRig:
    """The paper's rig at rest, with a camera 1380 mm above the attachment point's rest position."""
    world = SimWorld(params or SimParams(), seed=seed)
    settings = camera or SimCameraSettings()
    above = world.rest_attachment_m() + np.array([0.0, 0.0, CAMERA_HEIGHT_M])
    pinhole = PinholeCamera(
        position_m=(float(above[0]), float(above[1]), float(above[2])),
        focal_px=settings.focal_px,
        width_px=settings.width_px,
        height_px=settings.height_px,
    )
    # The renderer's noise stream is seeded apart from the physics' so that either can change alone.
    renderer = SimCameraRenderer(pinhole, seed=seed + 1_000_003, style=settings.style)
    return SimRig(
        world=world,
        servo=SimServoBus(world, limits or JointLimits()),
        camera=SimCamera(world, renderer),
        pinhole=pinhole,
    )

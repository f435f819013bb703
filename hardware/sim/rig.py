"""The simulated rig behind the same driver interfaces as the real one: servo bus and camera."""

from __future__ import annotations

from collections import deque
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
from hardware.sim.world import RigPose, SimWorld


class SimServoBus(ServoBus):
    """Hands clamped notch targets to the simulated servos."""

    def __init__(self, world: SimWorld, limits: JointLimits) -> None:
        super().__init__(limits)
        self._world = world

    def _send(self, targets: Targets) -> None:
        self._world.set_targets(targets)


class SimCamera(Camera):
    """Renders the world as it is now; each read is a new frame of the current state.

    With an exposure or a latency (`SimCameraSettings`) the camera instead captures one frame at
    the end of each tick, from the poses the rig passed through during its exposure
    (`capture`), and a read returns the frame captured `latency_frames` ticks earlier.
    """

    def __init__(
        self,
        world: SimWorld,
        renderer: SimCameraRenderer,
        latency_frames: int = 0,
        captures: bool = False,
    ) -> None:
        self._world = world
        self.renderer = renderer
        self._index = 0
        self._captured: deque[Frame] | None = None
        if captures:
            self._captured = deque(maxlen=latency_frames + 1)
            self.capture([world.pose()])

    @property
    def captures(self) -> bool:
        """Whether frames are captured as the rig advances (exposure or latency set)."""
        return self._captured is not None

    def capture(self, poses: list[RigPose]) -> None:
        """Expose one frame over `poses`, the last of them now, and queue it."""
        image = self.renderer.render_exposure(poses)
        self._captured.append(Frame(image, self._world.time_s, self._index))
        self._index += 1

    def read_latest(self) -> Frame:
        if self._captured is not None:
            return self._captured[0]
        frame = Frame(self.renderer.render(self._world.pose()), self._world.time_s, self._index)
        self._index += 1
        return frame


@dataclass(frozen=True)
class SimCameraSettings:
    """Resolution and focal length of the simulated camera (height fixed by the paper), and
    the two camera ingredients the calibrated rig lacks (issue 22, goal 4), both off by default.

    exposure_s: the shutter stays open this long before each frame. Paper section 2: the ball
    and patch are separated by "tuning the color gains, exposure time, light sensitivity" under
    "regular office lighting", where a webcam's exposure is tens of ms, while the ball moves
    ~2 m/s. Sampled at the physics step (round(exposure_s / 9 ms) poses ending at the frame),
    the frame is their mean: motion blur. 0: an instantaneous frame.
    latency_frames: frames reach the loop this many ticks after they were exposed (capture,
    transfer and processing at 11 Hz, section 3); 0: none.
    """

    width_px: int = DEFAULT_WIDTH_PX
    height_px: int = DEFAULT_HEIGHT_PX
    focal_px: float = DEFAULT_FOCAL_PX
    style: SceneStyle = field(default_factory=SceneStyle)
    exposure_s: float = 0.0
    latency_frames: int = 0

    @property
    def captures(self) -> bool:
        return self.exposure_s > 0 or self.latency_frames > 0


@dataclass
class SimRig:
    """A world and its two drivers; `advance` is what a simulated clock calls each tick."""

    world: SimWorld
    servo: SimServoBus
    camera: SimCamera
    pinhole: PinholeCamera

    exposure_steps: int = 0

    def advance(self, duration_s: float) -> None:
        """Advance the physics; a capturing camera exposes its frame over the last steps."""
        if not self.camera.captures:
            self.world.advance(duration_s)
            return
        step_s = self.world.params.timestep_s
        samples = max(1, self.exposure_steps)
        if (samples - 1) * step_s > duration_s:
            raise ValueError("the camera's exposure is longer than a tick")
        self.world.advance(duration_s - (samples - 1) * step_s)
        poses = [self.world.pose()]
        for _ in range(samples - 1):
            self.world.advance(step_s)
            poses.append(self.world.pose())
        self.camera.capture(poses)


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
    camera = SimCamera(world, renderer, settings.latency_frames, captures=settings.captures)
    return SimRig(
        world=world,
        servo=SimServoBus(world, limits or JointLimits()),
        camera=camera,
        pinhole=pinhole,
        exposure_steps=round(settings.exposure_s / world.params.timestep_s),
    )

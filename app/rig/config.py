"""The rig configuration file (TOML): which drivers, camera, vision thresholds, loop and actions.

The [servo] and [camera] sections are the drivers' own configs (hardware.servo, hardware.camera),
not copies of them.

A bad file is refused on load with the offending key and the reason, before any device is opened.
Every value is finite and within what the rig can mean (a camera's frame period, a joint's
range, an image a camera takes), so that no file the loader takes can stall or kill the loop.
"""

from __future__ import annotations

import dataclasses
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator
from pydantic_core import ErrorDetails

from app.control.actions import (
    A1_AMPLITUDES_NOTCHES,
    A1_COST,
    FRAMES_PER_REVOLUTION,
    Action,
    Ellipse,
    Hold,
)
from app.control.clock import Clock, SimulatedClock, WallClock
from app.vision.thresholds import VisionThresholds
from hardware.camera.opencv import MAX_SIDE_PX, MIN_SIDE_PX, OpenCVCameraConfig
from hardware.interfaces import (
    NEUTRAL_NOTCH,
    Camera,
    DriverFault,
    JointLimits,
    ServoBus,
    Targets,
)
from hardware.servo import CONFIGS, ServoConfig, open_servo_bus
from hardware.sim.params import SimParams
from hardware.sim.projection import DEFAULT_FOCAL_PX, DEFAULT_HEIGHT_PX, DEFAULT_WIDTH_PX

if TYPE_CHECKING:
    from hardware.sim.camera import SceneStyle
    from hardware.sim.rig import SimRig

# One camera frame and one loop tick: the paper's rig, 8 frames of 90 ms per revolution.
LOOP_PERIOD_S = 0.090
# A tick is a camera frame: from a 100 fps camera to one frame in 2 s.
MIN_PERIOD_S, MAX_PERIOD_S = 0.01, 2.0
MAX_FRAMES_PER_REVOLUTION = 100

Notch = Annotated[int, Field(ge=0, le=254)]
Amplitude = Annotated[float, Field(ge=0, le=127)]  # notches either side of the centre
Side = Annotated[int, Field(ge=MIN_SIDE_PX, le=MAX_SIDE_PX)]


class RigKeyError(ValueError):
    """A check across keys of the file, naming the one key to change."""

    def __init__(self, key: str, message: str) -> None:
        super().__init__(message)
        self.key = key


class _Section(BaseModel):
    # A refusal never echoes a value back: the file may hold secrets (hardware.secrets).
    model_config = ConfigDict(
        extra="forbid", frozen=True, allow_inf_nan=False, hide_input_in_errors=True
    )


_CALIBRATED = SimParams()
Gain = Annotated[float, Field(gt=0, le=50)]
RotorInertia = Annotated[float, Field(ge=0, le=0.1)]
# The SimParams fields a rig file may set: the servo gain Table 1's α = 1 row calibrates, and the
# structural ingredients (docs/calibration.md, "Variant rigs"). Everything else is calibrated once.
PHYSICS_KEYS = (
    "timestep_s",
    "servo_kp_nm_per_rad",
    "link1_bend_compliance_rad_per_nm",
    "link1_sag_compliance_rad_per_nm",
    "link1_flex_damping_ratio",
    "cord_compliance_m_per_n",
    "cord_damping_ratio",
    "servo_rotor_inertia_kgm2",
)


class SimSection(_Section):
    """The simulated rig: its seed (disturbances, sensor noise), its camera, and the physics a
    variant rig changes (`PHYSICS_KEYS` of `hardware.sim.params.SimParams`; the defaults are the
    calibrated rig's, docs/calibration.md). Every ingredient defaults to off."""

    seed: int = Field(0, ge=0, le=2**32 - 1)
    width_px: Side = DEFAULT_WIDTH_PX
    height_px: Side = DEFAULT_HEIGHT_PX
    focal_px: float = Field(DEFAULT_FOCAL_PX, gt=0, le=100_000)
    exposure_s: float = Field(0.0, ge=0, le=MAX_PERIOD_S)  # at most a tick (RigConfig checks)
    latency_frames: int = Field(0, ge=0, le=10)
    # RK4 step: 9 ms (calibrated) or a divisor of it, for a stiffer ingredient spring (× CPU).
    timestep_s: Literal[0.009, 0.0045, 0.003] = _CALIBRATED.timestep_s
    servo_kp_nm_per_rad: tuple[Gain, Gain] = _CALIBRATED.servo_kp_nm_per_rad
    link1_bend_compliance_rad_per_nm: float = Field(0.0, ge=0, le=2.0)
    link1_sag_compliance_rad_per_nm: float = Field(0.0, ge=0, le=2.0)
    link1_flex_damping_ratio: float = Field(_CALIBRATED.link1_flex_damping_ratio, ge=0, le=1)
    cord_compliance_m_per_n: float = Field(0.0, ge=0, le=0.2)
    cord_damping_ratio: float = Field(_CALIBRATED.cord_damping_ratio, ge=0, le=1)
    servo_rotor_inertia_kgm2: tuple[RotorInertia, RotorInertia] = (
        _CALIBRATED.servo_rotor_inertia_kgm2
    )

    @model_validator(mode="after")
    def _springs_the_step_integrates(self) -> SimSection:
        from hardware.sim.structure import TooStiff, check_springs, has_springs

        params = self.params()
        if not has_springs(params):
            return self  # rig.xml as calibrated; loading a rig file imports no MuJoCo
        from hardware.sim.world import RIG_XML

        try:
            check_springs(params, RIG_XML)
        except TooStiff as error:
            raise RigKeyError(f"sim.{error.field}", str(error)) from None
        return self

    def params(self) -> SimParams:
        """The simulator's physics: the calibrated SimParams with this section's keys."""
        return dataclasses.replace(_CALIBRATED, **{k: getattr(self, k) for k in PHYSICS_KEYS})


class LoopSection(_Section):
    period_s: float = Field(LOOP_PERIOD_S, ge=MIN_PERIOD_S, le=MAX_PERIOD_S)


class SettleSection(_Section):
    """How an exploration or evaluation waits for the ball to rest before its first transition:
    hold until H̄ <= rest_h_bar_px for `revolutions` revolutions in a row, at most
    `max_revolutions`. The defaults fit the simulated rig (`python benchmarks/settle.py`): a ball
    left hanging stirs to H̄ p95 6.1 px (max 7.2), and from the a1 orbit two revolutions in a
    row within 6.5 px come after 10–15 of hold. Set a real rig's band from its own camera."""

    rest_h_bar_px: float = Field(6.5, gt=0, le=MAX_SIDE_PX)
    revolutions: int = Field(2, ge=1, le=1000)
    max_revolutions: int = Field(30, ge=0, le=10_000)


class ActionsSection(_Section):
    """The two actions; a1's ellipse must stay within the joint limits (RigConfig checks)."""

    a1_amplitudes_notches: tuple[Amplitude, Amplitude] = A1_AMPLITUDES_NOTCHES
    frames_per_revolution: int = Field(FRAMES_PER_REVOLUTION, ge=3, le=MAX_FRAMES_PER_REVOLUTION)
    a1_cost: float = Field(A1_COST, ge=0, le=1e6)
    center_notches: tuple[Notch, Notch] = (NEUTRAL_NOTCH, NEUTRAL_NOTCH)

    def check_within(self, limits: JointLimits) -> None:
        """RigKeyError unless every a1 target lies within the limits: a target beyond them
        would be clamped on every tick, the arm jumping between its limits."""
        for joint in range(2):
            center = self.center_notches[joint]
            lower, upper = limits.lower_notches[joint], limits.upper_notches[joint]
            if not lower <= center <= upper:
                raise RigKeyError(
                    "actions.center_notches",
                    f"joint {joint + 1}'s centre {center} is outside its limits {lower}..{upper}",
                )
            amplitude = self.a1_amplitudes_notches[joint]
            low, high = round(center - amplitude), round(center + amplitude)
            if low < lower or high > upper:
                raise RigKeyError(
                    "actions.a1_amplitudes_notches",
                    f"joint {joint + 1}'s ellipse spans {low}..{high} notches, beyond its limits "
                    f"{lower}..{upper}",
                )

    def build(self) -> dict[str, Action]:
        return {
            "a0": Hold(frames=self.frames_per_revolution),
            "a1": Ellipse(
                amplitudes_notches=self.a1_amplitudes_notches,
                frames=self.frames_per_revolution,
                cost=self.a1_cost,
                center=self.center_notches,
            ),
        }


# A rig's name: what its runs, policies and settings are filed under in a shared database.
RIG_NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$"


class RigConfig(_Section):
    """A whole rig: `kind = "sim"` uses [sim]; `kind = "real"` needs [servo], [camera] and a
    `name` (a real rig filed under the simulator's name would mix their runs and lease)."""

    name: str = Field("sim", pattern=RIG_NAME_PATTERN, description="the rig's name in the database")
    kind: Literal["sim", "real"] = "sim"
    sim: SimSection = SimSection()
    servo: ServoConfig | None = None  # [servo]: the driver's own config, picked by `protocol`
    camera: OpenCVCameraConfig | None = None
    vision: VisionThresholds = VisionThresholds()
    loop: LoopSection = LoopSection()
    settle: SettleSection = SettleSection()
    actions: ActionsSection = ActionsSection()

    @model_validator(mode="after")
    def _a_real_rig_is_complete(self) -> RigConfig:
        if self.kind == "real":
            for section in ("servo", "camera"):
                if getattr(self, section) is None:
                    raise RigKeyError(section, f"a real rig needs its [{section}] section")
            if "name" not in self.model_fields_set:
                raise RigKeyError(
                    "name",
                    "a real rig must be named: its runs, policies and lease are filed under it "
                    '(the simulated rig is "sim")',
                )
        self.actions.check_within(self.joint_limits)
        if self.sim.exposure_s > self.loop.period_s:
            raise RigKeyError(
                "sim.exposure_s", "the exposure is longer than a frame (loop.period_s)"
            )
        return self

    @property
    def joint_limits(self) -> JointLimits:
        """The limits the servo layer clamps to: the [servo] section's, the simulator's own."""
        if self.kind == "real" and self.servo is not None:
            return self.servo.limits
        return JointLimits()

    def replace(self, section: str, **fields: Any) -> RigConfig:
        """A copy with some keys of one section changed, validated as in a rig file
        (RigConfigError naming the key)."""
        current = getattr(self, section)
        data = self.model_dump() | {section: current.model_dump() | fields}
        return _validated(data, f"[{section}]")


class RigConfigError(ValueError):
    """The rig file is unreadable or invalid; the message names the key and the reason."""


def load_rig_config(path: Path) -> RigConfig:
    """Parse and validate a rig TOML file."""
    try:
        data = tomllib.loads(Path(path).read_text())
    except (OSError, tomllib.TOMLDecodeError) as error:
        raise RigConfigError(f"{path}: {error}") from None
    return _validated(data, str(path))


def _validated(data: dict[str, Any], where: str) -> RigConfig:
    """The config of a rig file's contents; RigConfigError on one line, each problem named by
    its key."""
    try:
        return RigConfig.model_validate(data)
    except ValidationError as error:
        problems = "; ".join(f"{_key(e)}: {_message(e)}" for e in error.errors())
        raise RigConfigError(f"{where}: {problems}") from None


def _message(error: ErrorDetails) -> str:
    return " ".join(error["msg"].removeprefix("Value error, ").split())


def _key(error: ErrorDetails) -> str:
    """The file's key an error is about: a [servo] error is located by the driver's name (its
    `protocol` tag) in pydantic, which is no key of the file; a wrong `protocol` is that key; a
    check across keys names its own (RigKeyError)."""
    cause = error.get("ctx", {}).get("error")
    if isinstance(cause, RigKeyError):
        return cause.key
    loc = [str(part) for part in error["loc"]]
    if loc[:1] == ["servo"] and len(loc) > 1 and loc[1] in CONFIGS:
        loc.pop(1)
    if error["type"] == "union_tag_invalid":
        loc.append(error["ctx"]["discriminator"].strip("'"))
    return ".".join(loc) or "file"


@dataclass
class Rig:
    """The drivers and the loop's clock, ready for a ControlLoop.

    startup_faults: why drivers could not be opened (an unplugged port or camera); those drivers
    are closed until the loop's reset reconnects them.
    """

    kind: str
    servo: ServoBus
    camera: Camera
    clock: Clock
    actions: dict[str, Action]
    thresholds: VisionThresholds
    startup_faults: tuple[str, ...] = ()
    sim: SimRig | None = None  # the simulated world behind the drivers, for a simulated rig
    release_on_estop: bool = False  # [servo] estop = "release": e-stop stops the servo pulses
    home_targets: Targets = (NEUTRAL_NOTCH, NEUTRAL_NOTCH)  # held when idle: a1's centre

    def close(self) -> None:
        self.servo.close()
        self.camera.close()


def open_rig(
    config: RigConfig,
    sim_speed: float = 1.0,
    params: SimParams | None = None,
    style: SceneStyle | None = None,
) -> Rig:
    """Open the configured drivers; `sim_speed` is how many times faster than real time a
    simulated rig runs (math.inf: as fast as possible). A real rig always runs at real time.
    The simulator's physics is the [sim] section's (`SimSection.params`); `params` and `style`
    replace it and the scene (experiments on the simulator itself only).

    A real driver that cannot be opened is returned closed with its fault in `startup_faults`;
    a config the drivers reject (ValueError) still raises.
    """
    period = config.loop.period_s
    actions = config.actions.build()
    if config.kind == "sim":
        from hardware.sim.camera import SceneStyle
        from hardware.sim.rig import SimCameraSettings, build_sim_rig

        sim = config.sim
        camera = SimCameraSettings(
            sim.width_px,
            sim.height_px,
            sim.focal_px,
            style or SceneStyle(),
            exposure_s=sim.exposure_s,
            latency_frames=sim.latency_frames,
        )
        world = build_sim_rig(seed=sim.seed, params=params or sim.params(), camera=camera)
        clock: Clock = SimulatedClock(period, world.advance, speed=sim_speed)
        return Rig(
            "sim",
            world.servo,
            world.camera,
            clock,
            actions,
            config.vision,
            sim=world,
            home_targets=config.actions.center_notches,
        )
    servo, frames = _real_drivers(config)
    faults = tuple(fault for fault in map(_connect, (servo, frames)) if fault is not None)
    release = config.servo.estop == "release"
    clock = WallClock(period)
    return Rig(
        "real",
        servo,
        frames,
        clock,
        actions,
        config.vision,
        faults,
        release_on_estop=release,
        home_targets=config.actions.center_notches,
    )


def _connect(driver: ServoBus | Camera) -> str | None:
    """Open a driver; the fault's message if it cannot be opened."""
    try:
        driver.reconnect()
    except DriverFault as fault:
        return str(fault)
    return None


def _real_drivers(config: RigConfig) -> tuple[ServoBus, Camera]:
    """The configured servo bus and camera, both still closed."""
    from hardware.camera.opencv import OpenCVCamera

    camera = OpenCVCamera(config.camera, connect=False)
    return open_servo_bus(config.servo, connect=False), camera

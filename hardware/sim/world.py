"""The simulated rig: MuJoCo physics of arm, tube and ball, driven by notch targets."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

# Frames are drawn with OpenCV, never with MuJoCo's OpenGL renderer: without this, importing
# mujoco loads GLFW, about a tenth of `gyre sim`'s start-up. A backend the user chose is kept.
os.environ.setdefault("MUJOCO_GL", "disable")

import mujoco
import numpy as np

from hardware.interfaces import NEUTRAL_NOTCH, Targets
from hardware.sim import structure
from hardware.sim.params import SimParams

RIG_XML = Path(__file__).with_name("rig.xml")
RADIANS_PER_NOTCH = math.pi / 254.0
DISTURBANCE_DRAWS = 256  # forces drawn at a time: the same stream as one at a time, fewer calls


Point3 = Sequence[float]  # x, y, z in metres (a list, tuple or array)


@dataclass(frozen=True)
class RigPose:
    """Key points of the rig in world metres, and the two joint angles."""

    shoulder_m: Point3
    elbow_m: Point3
    elbow_low_m: Point3
    attachment_m: Point3
    tube_end_m: Point3
    ball_m: Point3
    joint_angles_rad: tuple[float, float]


def notch_offset_rad(notch: int) -> float:
    """Joint angle relative to the rest pose for a servo command in notches."""
    return (notch - NEUTRAL_NOTCH) * RADIANS_PER_NOTCH


def _z_quat(angle_rad: float) -> list[float]:
    return [math.cos(angle_rad / 2), 0.0, 0.0, math.sin(angle_rad / 2)]


def build_model(params: SimParams) -> mujoco.MjModel:
    """Compile rig.xml with the masses, damping, servo gains and rest pose of `params`, and the
    structural ingredients it switches on (hardware.sim.structure)."""
    p = params
    flex, cord = structure.has_flex(p), p.cord_compliance_m_per_n > 0
    if flex or cord:
        structure.check_springs(p, RIG_XML)
        spec = mujoco.MjSpec.from_string(structure.restructured_xml(RIG_XML, p))
    else:
        spec = mujoco.MjSpec.from_file(str(RIG_XML))
    spec.option.timestep = p.timestep_s
    if not p.damping:
        spec.option.density = 0.0
        spec.option.viscosity = 0.0

    link1, link2 = spec.body("link1"), spec.body("link2")
    tube, ball = spec.body("tube"), spec.body("ball")
    # The rest pose lives in the bodies' frames, so qpos of j1, j2 is the offset from rest.
    link1.quat = _z_quat(p.rest_angles_rad[0])
    link2.quat = _z_quat(p.rest_angles_rad[1])
    link2.pos = [p.link1_m / 2 if flex else p.link1_m, 0.0, -p.link_offset_m]
    link1.pos = [0.0, 0.0, p.link_offset_m]
    tube.pos = [p.link2_m, 0.0, 0.0]
    ball.pos = [0.0, 0.0, -p.tube_m]

    link1.mass = p.link1_mass_kg
    link2.mass = p.link2_mass_kg
    tube.mass = p.tube_mass_kg
    tube.ipos = [0.0, 0.0, -p.tube_m / 2]
    rod_inertia = p.tube_mass_kg * p.tube_m**2 / 12
    tube.inertia = [rod_inertia, rod_inertia, 1e-9]
    ball.mass = p.ball_mass_kg
    ball.ipos = [0.0, 0.0, -p.ball_radius_m]
    shell_inertia = 2.0 / 3.0 * p.ball_mass_kg * p.ball_radius_m**2
    ball.inertia = [shell_inertia] * 3
    spec.geom("ball").size = [p.ball_radius_m, 0.0, 0.0]
    spec.geom("ball").pos = [0.0, 0.0, -p.ball_radius_m]
    # Blunt-drag coefficient of MuJoCo's ellipsoid model: F = C_blunt ρ A v², so C_D / 2.
    spec.geom("ball").fluid_coefs = [p.ball_drag_coefficient / 2, 0.25, 1.5, 1.0, 1.0]
    spec.geom("tube").fromto = [0.0, 0.0, 0.0, 0.0, 0.0, -p.tube_m]

    for name in ("u1x", "u1y", "u2x", "u2y"):
        spec.joint(name).damping = [p.ujoint_damping_nms_per_rad if p.damping else 0.0, 0.0, 0.0]

    for i, joint in enumerate(("j1", "j2")):
        if p.arm_fixed:
            spec.delete(spec.actuator(f"servo{i + 1}"))
            spec.delete(spec.actuator(f"servo{i + 1}_ff"))
            spec.delete(spec.joint(joint))
            continue
        kp, kv = p.servo_kp_nm_per_rad[i], p.servo_kv_nms_per_rad[i]
        servo = spec.actuator(f"servo{i + 1}")
        servo.gainprm[0] = kp
        servo.biasprm[:3] = [0.0, -kp, 0.0]
        # The D term on q̇ is joint damping, which the Euler integrator treats implicitly.
        spec.joint(joint).damping = [kv, 0.0, 0.0]
        spec.joint(joint).actfrcrange = [-p.stall_torque_nm[i], p.stall_torque_nm[i]]
        if p.servo_rotor_inertia_kgm2[i] > 0:
            spec.joint(joint).armature = p.servo_rotor_inertia_kgm2[i]
    if flex:
        structure.apply_flex(spec, p, RIG_XML)
    if cord:
        structure.apply_cord(spec, p)
    return spec.compile()


class SimWorld:
    """The rig under simulation: set notch targets, advance time, read the pose.

    Servo references approach their targets at the rated speed; between events (a reference
    arriving, a disturbance redrawn) the physics runs in one mj_step call, so advance(0.72)
    costs a handful of Python calls.
    """

    def __init__(self, params: SimParams | None = None, seed: int = 0) -> None:
        self.params = params or SimParams()
        self.seed = seed
        self.model = build_model(self.params)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self._ball_body = m.body("ball").id
        self._ball_geom = m.geom("ball").id
        self._link1_body = m.body("link1").id
        # Where link 1 ends: its own body's x axis, or the part beyond its flex hinge.
        flexes = structure.has_flex(self.params)
        self._link1_end_body = m.body("link1_tip").id if flexes else self._link1_body
        self._link1_end_reach_m = self.params.link1_m / 2 if flexes else self.params.link1_m
        self._link2_body = m.body("link2").id
        self._tube_body = m.body("tube").id
        self._pose_bodies = [self._link1_body, self._link2_body, self._tube_body, self._ball_body]
        self._arm_qpos = (
            [] if self.params.arm_fixed else [m.joint(j).qposadr[0] for j in ("j1", "j2")]
        )
        self._dt = m.opt.timestep
        self._disturbance_steps = max(1, round(self.params.disturbance_interval_s / self._dt))
        self._max_step_rad = [v * self._dt for v in self.params.rated_speed_rad_s]
        self._kv = self.params.servo_kv_nms_per_rad
        # Views of the arrays read and written every step: MjData's buffers never move, and
        # each attribute read of MjData makes a new array object.
        d = self.data
        self._act, self._ctrl, self._xfrc = d.act, d.ctrl, d.xfrc_applied
        self._qpos, self._xpos, self._xmat, self._geom_xpos = d.qpos, d.xpos, d.xmat, d.geom_xpos
        self.reset()

    @property
    def time_s(self) -> float:
        return self._steps * self._dt

    def reset(self) -> None:
        """Ball hanging at rest, arm at neutral, t = 0, disturbance stream restarted."""
        mujoco.mj_resetData(self.model, self.data)
        self._rng = np.random.default_rng(self.seed)
        self._forces: list[list[float]] = []
        self._steps = 0
        self._requested_s = 0.0
        self._steps_to_redraw = 0
        self._targets = [0.0] * len(self._arm_qpos)
        mujoco.mj_forward(self.model, self.data)

    def set_targets(self, targets: Targets) -> None:
        """Command both servos in notches (j1, j2); the references then slew toward them."""
        if self.params.arm_fixed:
            return
        self._targets = [notch_offset_rad(int(t)) for t in targets]

    def advance(self, duration_s: float) -> None:
        """Integrate `duration_s` of physics, to the time step nearest the requested time."""
        self._requested_s += duration_s
        remaining = round(self._requested_s / self._dt) - self._steps
        while remaining > 0:
            if self._steps_to_redraw == 0:
                self._redraw_disturbance()
            n = min(remaining, self._steps_to_redraw, self._set_servo_rates())
            mujoco.mj_step(self.model, self.data, nstep=n)
            remaining -= n
            self._steps += n
            self._steps_to_redraw -= n

    def _set_servo_rates(self) -> int:
        """Set each reference's rate toward its target; return the steps until one arrives.

        A reference k steps from its target moves gap/(k·dt), at most the rated speed, so it
        lands on the target exactly at a step boundary; arrived ones are snapped and held.
        """
        act = self._act
        references = act.tolist()
        ctrl = [0.0] * (2 * len(references))
        steps = 1 << 30
        for i, (target, reference) in enumerate(zip(self._targets, references, strict=True)):
            gap = target - reference
            if abs(gap) < 1e-9:
                act[i] = target
                continue
            k = max(1, math.ceil(abs(gap) / self._max_step_rad[i] - 1e-9))
            rate = gap / (k * self._dt)
            ctrl[2 * i] = rate
            ctrl[2 * i + 1] = self._kv[i] * rate
            steps = min(steps, k)
        self._ctrl[:] = ctrl
        return steps

    def _redraw_disturbance(self) -> None:
        self._steps_to_redraw = self._disturbance_steps
        if self.params.disturbances:
            if not self._forces:
                draws = self._rng.normal(
                    0.0, self.params.disturbance_force_n, (DISTURBANCE_DRAWS, 3)
                )
                self._forces = draws.tolist()[::-1]
            self._xfrc[self._ball_body, :3] = self._forces.pop()

    def pose(self) -> RigPose:
        """Key points of the rig now, as plain floats (the renderer's arithmetic is scalar)."""
        p = self.params
        mujoco.mj_kinematics(self.model, self.data)
        # Whole arrays to lists, then picked: cheaper than numpy's fancy indexing.
        qpos, xpos = self._qpos.tolist(), self._xpos.tolist()
        offsets = [qpos[a] for a in self._arm_qpos] or [0.0, 0.0]
        shoulder, elbow_low, attachment, tube_end = (xpos[b] for b in self._pose_bodies)
        # Link 1 runs along its body's x axis, the first column of its rotation matrix.
        end = self._link1_end_body
        start = xpos[end]
        axis = self._xmat[end, 0::3].tolist()
        reach = self._link1_end_reach_m
        return RigPose(
            shoulder_m=shoulder,
            elbow_m=[s + a * reach for s, a in zip(start, axis, strict=True)],
            elbow_low_m=elbow_low,
            attachment_m=attachment,
            tube_end_m=tube_end,
            ball_m=self._geom_xpos[self._ball_geom].tolist(),
            joint_angles_rad=(p.rest_angles_rad[0] + offsets[0], p.rest_angles_rad[1] + offsets[1]),
        )

    def mechanical_energy_j(self) -> float:
        """Kinetic plus gravitational potential energy of all bodies."""
        mujoco.mj_forward(self.model, self.data)
        mujoco.mj_energyPos(self.model, self.data)
        mujoco.mj_energyVel(self.model, self.data)
        return float(self.data.energy[0] + self.data.energy[1])

    def rest_attachment_m(self) -> np.ndarray:
        """The attachment point at the neutral pose (where the camera is centred)."""
        p = self.params
        a1, a2 = p.rest_angles_rad
        return np.array(
            [
                p.link1_m * math.cos(a1) + p.link2_m * math.cos(a1 + a2),
                p.link1_m * math.sin(a1) + p.link2_m * math.sin(a1 + a2),
                0.0,
            ]
        )

"""The structural ingredients a variant rig may switch on (docs/calibration.md, "Variant rigs").

Off by default, each changes nothing: the default rig replays the trajectory and the frames
recorded before the ingredients existed (tests/sim/fixtures/record_default_trajectory.py), bit for
bit. On, each does what its physics says.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np
import pytest

from app.control.actions import Ellipse
from app.control.programs import ScheduleProgram
from app.rig.config import RigConfig
from app.rig.simulate import sim_session
from app.vision.detect import detect
from app.vision.thresholds import VisionThresholds
from hardware.sim.params import SimParams
from hardware.sim.rig import SimCameraSettings, build_sim_rig
from hardware.sim.world import SimWorld
from tests.sim.fixtures.record_default_trajectory import drive

FIXTURE = json.loads(
    (Path(__file__).parent / "fixtures" / "default_trajectory_seed0.json").read_text()
)
QUIET = replace(SimParams(), disturbances=False)

# Each ingredient's secondary setting changed while its switch stays off: still today's rig.
DORMANT = {
    "link flex damping": replace(SimParams(), link1_flex_damping_ratio=0.5),
    "cord damping": replace(SimParams(), cord_damping_ratio=0.5),
}
ON = {
    "bending link": replace(SimParams(), link1_bend_compliance_rad_per_nm=0.2),
    "sagging link": replace(SimParams(), link1_sag_compliance_rad_per_nm=0.2),
    "stretching cord": replace(SimParams(), cord_compliance_m_per_n=0.02),
    "servo rotor inertia": replace(SimParams(), servo_rotor_inertia_kgm2=(3e-3, 2e-4)),
}


def test_the_default_rig_replays_the_recorded_trajectory_and_frames_bit_for_bit():
    for rig in (build_sim_rig(seed=0), build_sim_rig(seed=0, params=RigConfig().sim.params())):
        states, digests = drive(rig)
        assert states == FIXTURE["states"]
        assert digests == FIXTURE["frame_sha256"]


@pytest.mark.parametrize("name", DORMANT)
def test_an_ingredient_switched_off_changes_nothing(name):
    states, digests = drive(build_sim_rig(seed=0, params=DORMANT[name]))
    assert states == FIXTURE["states"]
    assert digests == FIXTURE["frame_sha256"]


def test_a_camera_with_neither_exposure_nor_latency_is_todays():
    states, digests = drive(build_sim_rig(seed=0, camera=SimCameraSettings(exposure_s=0.0)))
    assert (states, digests) == (FIXTURE["states"], FIXTURE["frame_sha256"])


@pytest.mark.parametrize("name", ON)
def test_an_ingredient_switched_on_changes_the_trajectory(name):
    states, _ = drive(build_sim_rig(seed=0, params=ON[name]))
    assert len(states) == len(FIXTURE["states"]) and states != FIXTURE["states"]


def settled(world: SimWorld, seconds: float = 3.0, tail_s: float = 1.0) -> dict[str, float]:
    """Each joint's mean qpos over the last `tail_s` of `seconds` of holding at neutral."""
    world.set_targets((127, 127))
    world.advance(seconds - tail_s)
    samples = []
    for _ in range(100):
        world.advance(tail_s / 100)
        samples.append(world.data.qpos.copy())
    mean = np.mean(samples, axis=0)
    m = world.model
    return {m.joint(i).name: float(mean[m.jnt_qposadr[i]]) for i in range(m.njnt)}


@pytest.mark.parametrize("compliance", [0.1, 0.2, 0.4])
def test_link_1_bends_under_a_torque_in_proportion_to_its_compliance(compliance):
    """A pure torque about z on link 2 passes through servo 2 into link 1's far half: at rest the
    in-plane flex hinge turns by compliance × torque (its spring carries it all)."""
    world = SimWorld(replace(QUIET, link1_bend_compliance_rad_per_nm=compliance))
    torque_nm = 0.05
    world.data.xfrc_applied[world.model.body("link2").id, 3:] = (0.0, 0.0, torque_nm)
    bend = settled(world)["flex_bend"]
    assert bend == pytest.approx(compliance * torque_nm, rel=0.03)


@pytest.mark.parametrize("compliance", [0.1, 0.2, 0.4])
def test_link_1_sags_under_what_it_carries_in_proportion_to_its_compliance(compliance):
    """At rest the sag hinge carries the weight of everything beyond it: it turns by compliance
    × (weight × horizontal lever about the hinge), nose down."""
    world = SimWorld(replace(QUIET, link1_sag_compliance_rad_per_nm=compliance))
    sag = settled(world)["flex_sag"]
    m, d = world.model, world.data
    tip = m.body("link1_tip").id
    beyond = [b for b in range(m.nbody) if _descends(m, b, tip)]
    hinge = m.joint("flex_sag").id
    moment_nm = sum(
        np.dot(
            np.cross(d.xipos[b] - d.xanchor[hinge], (0, 0, -9.81 * m.body_mass[b])), d.xaxis[hinge]
        )
        for b in beyond
    )
    assert sag == pytest.approx(compliance * moment_nm, rel=0.01)
    assert world.pose().attachment_m[2] < SimWorld(QUIET).pose().attachment_m[2]


def _descends(model: mujoco.MjModel, body: int, ancestor: int) -> bool:
    while body != 0:
        if body == ancestor:
            return True
        body = model.body_parentid[body]
    return False


@pytest.mark.parametrize("compliance", [0.01, 0.02, 0.04])
def test_the_cord_stretches_by_its_compliance_times_the_balls_weight_at_rest(compliance):
    world = SimWorld(replace(QUIET, cord_compliance_m_per_n=compliance))
    stretch = settled(world)["cord"]
    assert stretch == pytest.approx(compliance * world.params.ball_mass_kg * 9.81, rel=0.02)


def test_the_cord_stretches_further_in_the_high_orbit_where_the_ball_pulls_outward():
    """In the steady a1 orbit the cord's tension is the ball's weight over the cosine of its
    cone angle, plus its swing: the mean stretch is well above the resting one, and the ball's
    distance from the tube's end is the tube's end plus that stretch."""
    compliance = 0.02
    world = SimWorld(replace(SimParams(), cord_compliance_m_per_n=compliance))
    adr = world.model.joint("cord").qposadr[0]
    stretches = []
    for revolution in range(30):
        for targets in Ellipse().schedule((127, 127)):
            world.set_targets(targets)
            world.advance(0.09)
            if revolution >= 15:
                stretches.append(world.data.qpos[adr])
    resting = compliance * world.params.ball_mass_kg * 9.81
    assert np.mean(stretches) > 1.3 * resting
    pose = world.pose()
    ball_from_tube_end = np.linalg.norm(np.subtract(pose.ball_m, pose.tube_end_m))
    assert ball_from_tube_end == pytest.approx(world.params.ball_radius_m, abs=1e-9)


@pytest.mark.parametrize("joint", [0, 1])
@pytest.mark.parametrize("rotor_kgm2", [0.0, 1e-3, 6e-3])
def test_a_servos_rotor_inertia_limits_its_acceleration_at_stall(joint, rotor_kgm2):
    """At rest with its reference far ahead the servo drives at its stall torque, which must
    accelerate the rotor's J·N² as well as the arm (with the pendulum free to lag): the joint's
    acceleration is stall torque / (effective inertia of the arm + J)."""
    rotor = [0.0, 0.0]
    rotor[joint] = rotor_kgm2
    world = SimWorld(replace(QUIET, servo_rotor_inertia_kgm2=(rotor[0], rotor[1])))
    m, d = world.model, world.data
    full = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, full)
    dof = m.joint(("j1", "j2")[joint]).dofadr[0]
    arm_kgm2 = 1.0 / np.linalg.inv(full)[dof, dof] - rotor_kgm2
    d.act[joint] = 0.5  # the reference half a radian ahead: far beyond stall
    mujoco.mj_forward(m, d)
    stall = world.params.stall_torque_nm[joint]
    assert d.qacc[dof] == pytest.approx(stall / (arm_kgm2 + rotor_kgm2), rel=1e-6)
    assert arm_kgm2 == pytest.approx(_arm_inertia(joint), rel=1e-9)


def _arm_inertia(joint: int) -> float:
    """The effective inertia of a joint of the calibrated rig (no rotor), the pendulum free."""
    world = SimWorld(QUIET)
    full = np.zeros((world.model.nv, world.model.nv))
    mujoco.mj_fullM(world.model, world.data, full)
    return float(1.0 / np.linalg.inv(full)[joint, joint])


def frame_heights(config: RigConfig, plan: list[str]) -> list[float | None]:
    session = sim_session(seed=4, config=config)
    session.run(ScheduleProgram(plan))
    return [f.detection.h_px for f in session.recording.frames]


@pytest.mark.parametrize("latency", [1, 3])
def test_a_camera_latency_of_k_frames_delays_h_by_k_frames(latency):
    """A fixed schedule moves the rig the same way either way: with a latency of k the loop sees
    frame n − k at tick n, exactly."""
    plan = ["a1"] * 4 + ["a0"] * 2
    today = frame_heights(RigConfig(), plan)
    late = frame_heights(RigConfig().replace("sim", latency_frames=latency), plan)
    assert len(late) == len(today)
    assert late[latency:] == today[:-latency]
    assert late[:latency] != today[:latency]


@pytest.mark.parametrize("shift_m", [(0.04, 0.01), (0.0, 0.08), (-0.06, 0.06), (0.12, 0.0)])
def test_a_ball_smeared_along_its_path_is_seen_at_the_middle_of_it(shift_m):
    """Motion blur: exposed over 4 poses evenly along a straight path (the ball clear of the
    arm), the frame's ball centroid lies at the middle of the instantaneous centroids."""
    rig = build_sim_rig(seed=0, params=QUIET)
    renderer, thresholds = rig.camera.renderer, VisionThresholds()
    rest = rig.world.pose()
    start = np.add(rest.ball_m, (0.15, 0.15, 0.1))
    path = [replace(rest, ball_m=start + k / 3 * np.array([*shift_m, 0.0])) for k in range(4)]
    ends = [np.array(detect(renderer.render(pose), thresholds).ball_px) for pose in path[::3]]
    smeared = np.array(detect(renderer.render_exposure(path), thresholds).ball_px)
    length_px = np.linalg.norm(ends[1] - ends[0])
    assert length_px > 4.0
    assert np.linalg.norm(smeared - np.mean(ends, axis=0)) < 0.1 * length_px


def test_an_exposure_reads_the_moving_ball_where_it_was_during_the_exposure():
    """Over a steady orbit, the ball centroid a 36 ms exposure reads is nearer where the ball
    was in the middle of the exposure (the mean of the 4 poses it sampled) than at its end."""
    rig = build_sim_rig(seed=1, params=QUIET, camera=SimCameraSettings(exposure_s=0.036))
    exposed: list[list] = []
    capture = rig.camera.capture

    def recorded(poses):
        exposed.append([rig.pinhole.project(np.array(p.ball_m)) for p in poses])
        capture(poses)

    rig.camera.capture = recorded
    nearer_middle = []
    for revolution in range(20):
        for targets in Ellipse().schedule((127, 127)):
            rig.servo.write(targets)
            rig.advance(0.09)
            seen = detect(rig.camera.read_latest().image, VisionThresholds()).ball_px
            if revolution >= 10:
                middle, end = np.mean(exposed[-1], axis=0), exposed[-1][-1]
                nearer_middle.append(np.linalg.norm(seen - middle) < np.linalg.norm(seen - end))
    assert {len(poses) for poses in exposed} == {4}
    assert np.mean(nearer_middle) > 0.9

"""The simulated rig's physics: conservation, pendulum period, determinism, servos."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg

from app.control.actions import Ellipse
from hardware.interfaces import DEGREES_PER_NOTCH
from hardware.sim.params import SimParams
from hardware.sim.world import SimWorld, notch_offset_rad

CONSERVATIVE = replace(SimParams(), damping=False, disturbances=False, arm_fixed=True)


def slow_mode(p: SimParams) -> tuple[float, np.ndarray]:
    """Period and shape (tube angle, ball angle) of the pendulum's slow mode, from SimParams.

    Linearise tube + ball about a fixed attachment point in one vertical plane, with absolute
    angles φ1 (tube, length L, mass m_t, uniform rod) and φ2 (lower joint to ball centre,
    distance d = r, shell mass m_b, I_b = 2/3·m_b·r²):
        T = ½·(m_t·L²/3)·φ̇1² + ½·m_b·(L·φ̇1 + d·φ̇2)² + ½·I_b·φ̇2²
        V ≈ ½·g·(m_t·L/2 + m_b·L)·φ1² + ½·g·m_b·d·φ2²
    so M = [[m_t·L²/3 + m_b·L², m_b·L·d], [m_b·L·d, m_b·d² + I_b]], K = diag(…), and the
    mode frequencies are the square roots of the eigenvalues of M⁻¹K; the slow one is the swing.
    """
    m_t, m_b, length, d = p.tube_mass_kg, p.ball_mass_kg, p.tube_m, p.ball_radius_m
    i_b = 2.0 / 3.0 * m_b * p.ball_radius_m**2
    g = 9.81
    mass = np.array(
        [
            [m_t * length**2 / 3 + m_b * length**2, m_b * length * d],
            [m_b * length * d, m_b * d**2 + i_b],
        ]
    )
    stiffness = np.diag([g * (m_t * length / 2 + m_b * length), g * m_b * d])
    omega_sq, shapes = scipy.linalg.eigh(stiffness, mass)
    return 2 * math.pi / math.sqrt(omega_sq[0]), shapes[:, 0] / shapes[0, 0]


def released_swing(amplitude_rad: float) -> SimWorld:
    """The conservative rig (arm welded, no drag, no friction, no disturbances) with the
    pendulum released from rest in its slow mode."""
    world = SimWorld(CONSERVATIVE, seed=0)
    _, shape = slow_mode(CONSERVATIVE)
    qpos = world.data.qpos
    qpos[world.model.joint("u1x").qposadr[0]] = amplitude_rad
    qpos[world.model.joint("u2x").qposadr[0]] = amplitude_rad * (shape[1] - shape[0])
    return world


def test_energy_does_not_drift_over_a_minute_of_free_swing() -> None:
    """The semi-implicit Euler step conserves a nearby energy: E oscillates by a bounded
    O(ω·dt) but must not drift; the drift is the change of E averaged over a swing."""
    world = released_swing(0.3)
    swing_energy = world.mechanical_energy_j() - SimWorld(CONSERVATIVE).mechanical_energy_j()
    period_s, _ = slow_mode(CONSERVATIVE)
    samples = round(period_s / 0.01)
    energies = []
    while world.time_s < 60.0:
        world.advance(0.01)
        energies.append(world.mechanical_energy_j())
    drift = np.mean(energies[-samples:]) - np.mean(energies[:samples])
    assert abs(drift) < 0.01 * swing_energy
    assert np.ptp(energies) < 0.05 * swing_energy


def test_small_oscillation_period_matches_linearised_double_pendulum() -> None:
    expected_s, _ = slow_mode(CONSERVATIVE)
    world = released_swing(0.02)
    adr = world.model.joint("u1x").qposadr[0]
    dt = world.model.opt.timestep
    angles = []
    for _ in range(round(12 * expected_s / dt)):
        world.advance(dt)
        angles.append(world.data.qpos[adr])
    angles = np.array(angles)
    i = np.flatnonzero((angles[:-1] > 0) & (angles[1:] <= 0))
    crossings_s = (i + angles[i] / (angles[i] - angles[i + 1])) * dt
    measured_s = float(np.mean(np.diff(crossings_s)))
    assert measured_s == pytest.approx(expected_s, rel=0.02)


def a1_trajectory(seed: int, revolutions: int = 3) -> np.ndarray:
    world = SimWorld(seed=seed)
    states = []
    for _ in range(revolutions):
        for targets in Ellipse().schedule((127, 127)):
            world.set_targets(targets)
            world.advance(0.09)
            states.append(np.concatenate([world.data.qpos, world.data.qvel]))
    return np.array(states)


def test_same_seed_same_trajectory_different_seed_differs() -> None:
    first, again, other = a1_trajectory(5), a1_trajectory(5), a1_trajectory(6)
    np.testing.assert_array_equal(first, again)
    assert np.abs(first - other).max() > 1e-6


def test_reset_replays_the_same_trajectory() -> None:
    world = SimWorld(seed=2)
    world.set_targets((147, 157))
    world.advance(1.0)
    before = world.pose().ball_m
    world.reset()
    assert world.time_s == 0.0
    world.set_targets((147, 157))
    world.advance(1.0)
    np.testing.assert_array_equal(world.pose().ball_m, before)


def test_notches_convert_at_180_over_254_degrees() -> None:
    assert math.degrees(notch_offset_rad(128) - notch_offset_rad(127)) == pytest.approx(
        DEGREES_PER_NOTCH
    )
    assert notch_offset_rad(254) - notch_offset_rad(0) == pytest.approx(math.pi)
    world = SimWorld(replace(SimParams(), disturbances=False), seed=0)
    world.set_targets((167, 97))
    world.advance(2.0)
    # The ball set swinging by the step pushes the servos to and fro about their targets;
    # their mean position over two seconds is where the command put them.
    angles = []
    for _ in range(100):
        world.advance(0.02)
        angles.append(world.pose().joint_angles_rad)
    rest = world.params.rest_angles_rad
    expected = (
        rest[0] + math.radians(40 * DEGREES_PER_NOTCH),
        rest[1] - math.radians(30 * DEGREES_PER_NOTCH),
    )
    np.testing.assert_allclose(np.mean(angles, axis=0), expected, atol=0.1 * math.pi / 254)


@pytest.mark.parametrize("joint", [0, 1])
def test_servo_does_not_beat_its_rated_speed(joint: int) -> None:
    """A 100-notch step (70.9°) from rest: the joint stays behind a ramp at the rated speed."""
    world = SimWorld(replace(SimParams(), disturbances=False), seed=0)
    speed = world.params.rated_speed_rad_s[joint]
    step_notches = 100
    targets = [127, 127]
    targets[joint] += step_notches
    world.set_targets((targets[0], targets[1]))
    start = world.pose().joint_angles_rad[joint]
    step_rad = notch_offset_rad(127 + step_notches)
    dt = world.model.opt.timestep
    arrival_s = None
    while world.time_s < 1.0:
        world.advance(dt)
        moved = world.pose().joint_angles_rad[joint] - start
        assert moved <= speed * world.time_s + 0.01
        if arrival_s is None and moved >= step_rad - 0.01:
            arrival_s = world.time_s
    rated_s = step_rad / speed
    # Never early; carrying the arm and the ball it is slower than unloaded, but gets there.
    assert arrival_s is not None
    assert rated_s - 0.01 / speed <= arrival_s <= 2.0 * rated_s

"""Every free parameter of the simulated rig, with what it was calibrated against.

Calibration numbers: docs/calibration.md, generated from docs/calibration/rig.json, which
`.venv/bin/python benchmarks/calibrate_sim.py --out docs/calibration/rig.json` writes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class SimParams:
    """The rig's physics; override fields with dataclasses.replace."""

    # Geometry, paper section 2 (fixed, not calibrated).
    link1_m: float = 0.265
    link2_m: float = 0.115
    link_offset_m: float = 0.025
    tube_m: float = 0.215
    ball_radius_m: float = 0.075

    # The ball: a hollow plastic ball of 150 mm, a ~0.2 mm shell (I = 2/3 m r²), 15–20 g. Its
    # mass against the air drag sets how fast coasting drains the orbit (criterion 3) and how
    # hard it pulls the servos: 40 g and more drags the arm so that a1 no longer climbs
    # (criterion 1). At 15 g, θ = 0.96·H_hi holds H̄ 26.6 px for C̄ 2.53; at 25 g (servo gain
    # 3.0) θ = 0.94·H_hi lets the orbit collapse to 0.81·H_hi (Table 1's trade-off).
    ball_mass_kg: float = 0.015
    # The tube with its two universal-joint fittings. It sets the pendulum's period (0.99 s
    # here, 1.07 s with a 10 g tube) and so how far the 720 ms drive sits above resonance:
    # with 10 g a1 stays on the low branch; with 50 g a1 climbs in 3 revolutions (crit. 1).
    tube_mass_kg: float = 0.05
    # Link 1 with servo 2 riding on its end, and link 2 (estimates of a light arm with a
    # standard and a micro servo; they set how much the ball's pull deflects the arm).
    link1_mass_kg: float = 0.06
    link2_mass_kg: float = 0.015

    # Servos, paper section 2: stall torque 44.4 and 19 oz·in, no-load speed 60° per 230 and
    # 90 ms (fixed). Commands: angle = rest + (notch − 127)·π/254.
    stall_torque_nm: tuple[float, float] = (0.3135, 0.1342)
    rated_speed_rad_s: tuple[float, float] = (math.pi / 3 / 0.230, math.pi / 3 / 0.090)
    # P gain: the stall torque is reached at ~6.5° of error (a soft hobby servo, which the
    # swinging ball pushes to and fro by about a notch). Calibrated against Table 1's α = 1 row,
    # a measurement of the rig: under the paper's threshold (0.982·H_hi) it spent C̄ = 3.05; we
    # get 3.03 through the camera and vision (3.08 with the geometric H it was fitted with).
    # Softer servos (stall at 9°) spent 3.33 there, stiffer (stall at 4.5°) 2.72 (geometric H).
    servo_kp_nm_per_rad: tuple[float, float] = (2.75, 1.2375)
    # D gain: the motor's back-EMF, stall torque / no-load speed, so that an unloaded servo
    # tends to exactly its rated speed (test_physics); it leaves the servos underdamped.
    servo_kv_nms_per_rad: tuple[float, float] = (
        0.3135 / (math.pi / 3 / 0.230),
        0.1342 / (math.pi / 3 / 0.090),
    )
    # Joint angles at notch 127 (link 1 from +x, link 2 relative to link 1). The elbow angle
    # shapes the attachment point's ellipse: at 90° the orbit survives a coasting revolution
    # and is regained fastest, so threshold policies pay (criterion 5; 60° and 80° pay less).
    rest_angles_rad: tuple[float, float] = (0.0, math.pi / 2)

    # Viscous friction in each hinge of both universal joints: with the quadratic air drag it
    # sets the a0 decay (criterion 3: 8–14 revolutions, 10–14 at 2e-4); at 1e-3 the high
    # orbit is lost, at 6e-4 the α = 1 policy's gain over always-a1 shrinks to 0.1 (crit. 5).
    ujoint_damping_nms_per_rad: float = 5e-4
    # Drag coefficient of the ball, F = ½ ρ C_D A v²: 0.47, a smooth sphere at Re ≈ 10⁴–10⁵
    # (the ball at 2 m/s: Re ≈ 2·10⁴). Physics, not calibration: MuJoCo's ellipsoid model with
    # its default blunt coefficient would give C_D = 1.0, twice the drag of a real ball.
    ball_drag_coefficient: float = 0.47

    # Random force on the ball centre, each axis normal with this std (8 % of its weight),
    # redrawn every interval (draughts, cable twitches): keeps the resting ball stirring
    # (H_rest ≈ 1 px) and spreads the a0 transitions (criterion 4: spread after a1 4.0× that
    # after a0); at 0.015 N some seeds coast 15 revolutions, outside criterion 3.
    disturbance_force_n: float = 0.012
    disturbance_interval_s: float = 0.045

    # RK4 step (rig.xml); must divide the 90 ms tick. 9 ms keeps advance(0.72) under 2 ms of
    # CPU and drifts no energy (test_physics); semi-implicit Euler at 3 ms cost as much and
    # gained 2 % of the swing energy a minute.
    timestep_s: float = 0.009

    # Structural ingredients the calibrated model lacks (issue 22, goal 4), each off by default:
    # at these defaults the rig is the calibrated one, bit for bit (tests/sim/test_ingredients.py).
    # A variant rig file (docs/calibration/rigs/*.toml) switches them on in its [sim] section.
    #
    # Compliant link 1. Paper section 3: "the links are not completely rigid". Link 1 (265 mm,
    # servo 2 on its end) bends at its middle, lumped as a hinge with a spring: in the plane of
    # motion (about z, against the ball's centrifugal pull) and sagging (about the horizontal
    # normal of the link, under the weight of link 2, tube and ball). Compliance in rad per N·m;
    # 0 is rigid (no hinge). Its damping is a ratio of the flex mode's critical damping, with
    # everything beyond the hinge rigidly attached (structures: a few per cent).
    link1_bend_compliance_rad_per_nm: float = 0.0
    link1_sag_compliance_rad_per_nm: float = 0.0
    link1_flex_damping_ratio: float = 0.05
    # A stretching cord. Paper section 2: the 215 mm cord runs inside the tube, and section 3: the
    # ball's centrifugal forces are "transferred to the link via the connecting cord". An elastic
    # cord lets the ball slide along the tube's axis on a spring (m per N of tension; 0 is
    # inextensible, no slide joint), damped at a ratio of the ball's critical damping on it.
    cord_compliance_m_per_n: float = 0.0
    cord_damping_ratio: float = 0.05
    # The servos' acceleration limit. Paper section 2: direct drive, "without additional gear
    # boxes other than the ones already embedded within the servos": each servo's motor turns
    # N ≈ 200–350 times faster than its output, so its rotor's inertia J appears at the joint as
    # J·N² (kg·m²), which the stall torque has to accelerate along with the arm. A 130-size motor
    # (J ≈ 5·10⁻⁸) behind a standard servo's N ≈ 345 gives 6·10⁻³, two thirds of joint 1's load.
    # 0 (today) leaves the rotors out.
    servo_rotor_inertia_kgm2: tuple[float, float] = (0.0, 0.0)

    # Switches for the conservation tests: air drag and universal-joint friction; random
    # forces; the arm welded at its rest pose (its joints and servos removed).
    damping: bool = True
    disturbances: bool = True
    arm_fixed: bool = False

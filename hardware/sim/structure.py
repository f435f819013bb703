"""The structural ingredients that change rig.xml's bodies: a flexing link 1, a stretching cord.

Each is a joint the calibrated model does not have (hardware.sim.params, docs/calibration.md); with
both off `build_model` compiles rig.xml untouched. Their springs must stay slow enough for the RK4
step: a mode faster than `MAX_OMEGA_DT` / timestep is refused rather than integrated wrongly.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from hardware.sim.params import SimParams

if TYPE_CHECKING:
    import mujoco

# ω·dt of the stiffest spring the ingredients may add: RK4 is stable to 2.8, accurate well below.
MAX_OMEGA_DT = 1.0
# Of link 1's mass, the part between the shoulder and the flex hinge (a uniform beam); the rest,
# with servo 2, lies beyond it.
PROXIMAL_MASS_FRACTION = 1.0 / 3.0
FLEX_JOINTS = ("flex_bend", "flex_sag")


def has_flex(p: SimParams) -> bool:
    return p.link1_bend_compliance_rad_per_nm > 0 or p.link1_sag_compliance_rad_per_nm > 0


def has_springs(p: SimParams) -> bool:
    """Whether an ingredient adds a spring joint to rig.xml (a flex hinge or the cord's slide)."""
    return has_flex(p) or p.cord_compliance_m_per_n > 0


def restructured_xml(xml_path: Path, p: SimParams) -> str:
    """rig.xml with link 1 split at its middle by flex hinges and/or the cord's slide joint."""
    root = ET.parse(xml_path).getroot()
    bodies = {b.get("name"): b for b in root.iter("body")}
    if has_flex(p):
        link1 = bodies["link1"]
        tip = ET.Element("body", name="link1_tip", pos=f"{p.link1_m / 2} 0 0")
        if p.link1_bend_compliance_rad_per_nm > 0:
            ET.SubElement(tip, "joint", name="flex_bend", type="hinge", axis="0 0 1")
        if p.link1_sag_compliance_rad_per_nm > 0:
            ET.SubElement(tip, "joint", name="flex_sag", type="hinge", axis="0 1 0")
        for child in [c for c in link1 if c.get("name") in ("servo2", "link2")]:
            link1.remove(child)
            x, y, z = (float(v) for v in child.get("pos").split())
            child.set("pos", f"{x - p.link1_m / 2} {y} {z}")
            tip.append(child)
        # A placeholder: apply_flex gives both halves their share of link 1's mass.
        ET.SubElement(tip, "inertial", pos="0 0 0", mass="1", diaginertia="1 1 1")
        link1.append(tip)
    if p.cord_compliance_m_per_n > 0:
        ball = bodies["ball"]
        ball.insert(0, ET.Element("joint", name="cord", type="slide", axis="0 0 -1"))
    return ET.tostring(root, encoding="unicode")


@dataclass(frozen=True)
class Segment:
    """A rigid body's mass, centre of mass on its x axis (m) and diagonal inertia about it."""

    mass_kg: float
    com_x_m: float
    inertia_kgm2: tuple[float, float, float]


def split_link1(link1: Segment, split_x_m: float) -> tuple[Segment, Segment]:
    """Link 1 cut at `split_x_m` into a uniform proximal beam and the distal rest, keeping the
    whole link's mass, centre of mass and inertia about the shoulder; the distal segment's centre
    is given from the cut."""
    m_p = PROXIMAL_MASS_FRACTION * link1.mass_kg
    x_p = split_x_m / 2
    beam = m_p * split_x_m**2 / 12
    proximal = Segment(m_p, x_p, (PROXIMAL_MASS_FRACTION * link1.inertia_kgm2[0], beam, beam))
    m_d = link1.mass_kg - m_p
    x_d = (link1.mass_kg * link1.com_x_m - m_p * x_p) / m_d
    # The parallel-axis theorem about the shoulder for the two axes across the link.
    across = [
        link1.inertia_kgm2[i]
        + link1.mass_kg * link1.com_x_m**2
        - beam
        - m_p * x_p**2
        - m_d * x_d**2
        for i in (1, 2)
    ]
    if min(across) <= 0:
        raise ValueError("link 1's inertia cannot be split at its middle")
    axial = (1 - PROXIMAL_MASS_FRACTION) * link1.inertia_kgm2[0]
    return proximal, Segment(m_d, x_d - split_x_m, (axial, across[0], across[1]))


def flex_inertias_kgm2(p: SimParams, distal: Segment) -> tuple[float, float]:
    """Inertia about the flex hinge of the distal segment alone (the fastest mode: servo 2 does
    not hold what lies beyond) and with link 2, tube and ball at the attachment point rigidly
    attached (the mode its damping ratio refers to)."""
    own = distal.inertia_kgm2[2] + distal.mass_kg * distal.com_x_m**2
    elbow = p.rest_angles_rad[1]
    reach = math.hypot(p.link1_m / 2 + p.link2_m * math.cos(elbow), p.link2_m * math.sin(elbow))
    carried = own + (p.link2_mass_kg + p.tube_mass_kg + p.ball_mass_kg) * reach**2
    return own, carried


class TooStiff(ValueError):
    """An ingredient's spring is faster than the RK4 step integrates; names its SimParams field."""

    def __init__(self, field: str, omega_dt: float, timestep_s: float) -> None:
        super().__init__(
            f"too stiff for the {timestep_s * 1000:g} ms step (ω·dt = {omega_dt:.2f} > "
            f"{MAX_OMEGA_DT:g}): raise the compliance"
        )
        self.field = field


def link1_segments(p: SimParams, xml_path: Path) -> tuple[Segment, Segment]:
    """Link 1 (rig.xml's inertial, SimParams' mass) split at its middle."""
    inertial = ET.parse(xml_path).getroot().find(".//body[@name='link1']/inertial")
    com_x = float(inertial.get("pos").split()[0])
    inertia = tuple(float(v) for v in inertial.get("diaginertia").split())
    return split_link1(Segment(p.link1_mass_kg, com_x, inertia), p.link1_m / 2)


def check_springs(p: SimParams, xml_path: Path) -> None:
    """TooStiff unless every ingredient's spring is slow enough for the time step."""
    if has_flex(p):
        own, _ = flex_inertias_kgm2(p, link1_segments(p, xml_path)[1])
        for field in ("link1_bend_compliance_rad_per_nm", "link1_sag_compliance_rad_per_nm"):
            compliance = getattr(p, field)
            if compliance > 0:
                _check_mode(field, 1.0 / (compliance * own), p)
    if p.cord_compliance_m_per_n > 0:
        _check_mode(
            "cord_compliance_m_per_n", 1.0 / (p.cord_compliance_m_per_n * p.ball_mass_kg), p
        )


def apply_flex(spec: mujoco.MjSpec, p: SimParams, xml_path: Path) -> None:
    """Masses of the split link 1, and each flex hinge's spring and damping."""
    proximal, distal = link1_segments(p, xml_path)
    for body, segment in ((spec.body("link1"), proximal), (spec.body("link1_tip"), distal)):
        body.mass = segment.mass_kg
        body.ipos = [segment.com_x_m, 0.0, 0.0]
        body.inertia = list(segment.inertia_kgm2)
    _, carried = flex_inertias_kgm2(p, distal)
    compliances = (p.link1_bend_compliance_rad_per_nm, p.link1_sag_compliance_rad_per_nm)
    for name, compliance in zip(FLEX_JOINTS, compliances, strict=True):
        if compliance > 0:
            stiffness = 1.0 / compliance
            damping = 2 * p.link1_flex_damping_ratio * math.sqrt(stiffness * carried)
            spec.joint(name).stiffness = [stiffness, 0.0, 0.0]
            spec.joint(name).damping = [damping, 0.0, 0.0]


def apply_cord(spec: mujoco.MjSpec, p: SimParams) -> None:
    """The cord's spring (unstretched at the tube's length) and damping on the ball's slide."""
    stiffness = 1.0 / p.cord_compliance_m_per_n
    damping = 2 * p.cord_damping_ratio * math.sqrt(stiffness * p.ball_mass_kg)
    spec.joint("cord").stiffness = [stiffness, 0.0, 0.0]
    spec.joint("cord").damping = [damping, 0.0, 0.0]


def _check_mode(field: str, omega_sq: float, p: SimParams) -> None:
    omega_dt = math.sqrt(omega_sq) * p.timestep_s
    if omega_dt > MAX_OMEGA_DT:
        raise TooStiff(field, omega_dt, p.timestep_s)

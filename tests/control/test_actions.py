"""The two actions and the joint-limit guard every command passes through."""

import math

import pytest

from app.control.actions import Ellipse, Hold
from app.rig.config import ActionsSection
from hardware.interfaces import JointLimits, ServoBus, Targets


class RecordingBus(ServoBus):
    """A servo bus that keeps what reached the device."""

    def __init__(self, limits: JointLimits) -> None:
        super().__init__(limits)
        self.sent: list[Targets] = []

    def _send(self, targets: Targets) -> None:
        self.sent.append(targets)


def test_a1_is_the_papers_ellipse_of_eight_points_per_revolution():
    a1 = ActionsSection().build()["a1"]
    points = a1.schedule((127, 127))
    assert len(points) == 8 and a1.cost == 5.0
    j1 = [p[0] - 127 for p in points]
    j2 = [p[1] - 127 for p in points]
    assert max(j1) == 20 and min(j1) == -20
    assert max(j2) == 30 and min(j2) == -30
    # The revolution ends where it started, so back-to-back revolutions join without a jump.
    assert points[-1] == (147, 127)
    # Consecutive points are 45° apart on the ellipse.
    for k, (a, b) in enumerate(zip(j1, j2, strict=True), start=1):
        assert a == round(20 * math.cos(k * math.pi / 4))
        assert b == round(30 * math.sin(k * math.pi / 4))


def test_a0_holds_the_previous_targets_and_costs_nothing():
    a0 = Hold()
    assert a0.schedule((140, 101)) == [(140, 101)] * 8
    assert a0.cost == 0.0


def test_parametric_ellipse_and_its_validation():
    weak = Ellipse(amplitudes_notches=(10, 15), frames=6)
    assert len(weak.schedule((127, 127))) == 6
    with pytest.raises(ValueError, match="at least 3"):
        Ellipse(frames=2)
    with pytest.raises(ValueError, match="amplitudes"):
        Ellipse(amplitudes_notches=(-1, 5))


def test_every_command_is_clamped_into_the_joint_limits():
    bus = RecordingBus(JointLimits(lower_notches=(100, 90), upper_notches=(150, 160)))
    huge = Ellipse(amplitudes_notches=(120, 120))
    for targets in huge.schedule((127, 127)):
        bus.write(targets)
    for j1, j2 in bus.sent:
        assert 100 <= j1 <= 150 and 90 <= j2 <= 160
    assert bus.clamped_count > 0
    assert bus.write((127, 127)) == (127, 127)


def test_limits_must_be_ordered_and_within_the_controller_range():
    with pytest.raises(ValueError):
        JointLimits(lower_notches=(10, 200), upper_notches=(20, 100))
    with pytest.raises(ValueError):
        JointLimits(lower_notches=(0, 0), upper_notches=(255, 254))

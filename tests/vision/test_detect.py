"""Vision on rendered frames: centroids and H against the projected true centres."""

import numpy as np
import pytest

from app.vision.detect import detect
from app.vision.thresholds import VisionThresholds
from hardware.sim.camera import SimCameraRenderer
from hardware.sim.projection import PinholeCamera
from hardware.sim.world import RigPose

CAMERA = PinholeCamera(position_m=(0.0, 0.0, 1.38))


def pose_with_ball_at(ball_xy_m: tuple[float, float], ball_z_m: float = -0.15) -> RigPose:
    """The arm along −x ending at the origin (the attachment point), the ball elsewhere."""
    attachment = np.array([0.0, 0.0, 0.0])
    ball = np.array([*ball_xy_m, ball_z_m])
    direction = (attachment - ball) / np.linalg.norm(attachment - ball)
    return RigPose(
        shoulder_m=np.array([-0.30, -0.20, 0.025]),
        elbow_m=np.array([-0.115, 0.0, 0.025]),
        elbow_low_m=np.array([-0.115, 0.0, 0.0]),
        attachment_m=attachment,
        tube_end_m=ball + 0.075 * direction,
        ball_m=ball,
        joint_angles_rad=(0.0, 0.0),
    )


def unoccluded_ball_positions(count: int, seed: int) -> list[tuple[float, float]]:
    """Ball centres on an orbit-like ring on the far side of the attachment from the arm."""
    rng = np.random.default_rng(seed)
    angles = rng.uniform(-1.0, 1.0, count)
    radii = rng.uniform(0.16, 0.30, count)
    return [(r * np.cos(a), r * np.sin(a)) for r, a in zip(radii, angles, strict=True)]


@pytest.mark.parametrize("seed", range(20))
def test_centroids_and_h_match_the_projection_for_an_unoccluded_ball(seed):
    renderer = SimCameraRenderer(CAMERA, seed=seed)
    thresholds = VisionThresholds()
    for xy in unoccluded_ball_positions(5, seed):
        pose = pose_with_ball_at(xy)
        found = detect(renderer.render(pose), thresholds)
        assert found.ok, found.reason
        true_ball = CAMERA.project(pose.ball_m)
        true_patch = CAMERA.project(pose.attachment_m)
        assert np.hypot(*(np.array(found.ball_px) - true_ball)) < 0.5
        assert np.hypot(*(np.array(found.patch_px) - true_patch)) < 0.5
        assert abs(found.h_px - CAMERA.geometric_h_px(pose.ball_m, pose.attachment_m)) < 1.0


def test_a_ball_out_of_view_is_reported_not_guessed():
    renderer = SimCameraRenderer(CAMERA, seed=0)
    found = detect(renderer.render(pose_with_ball_at((3.0, 0.0))), VisionThresholds())
    assert not found.ok
    assert found.ball_px is None and found.h_px is None
    assert "ball" in found.reason
    assert found.patch_px is not None


def test_a_partly_occluded_ball_still_gives_the_centroid_of_its_visible_pixels():
    """With the ball hanging under the arm, link 2 and the patch hide part of it."""
    renderer = SimCameraRenderer(CAMERA, seed=0)
    pose = pose_with_ball_at((-0.04, 0.0), ball_z_m=-0.28)
    found = detect(renderer.render(pose), VisionThresholds())
    assert found.ok
    true_ball = CAMERA.project(pose.ball_m)
    offset = np.array(found.ball_px) - true_ball
    # The hidden part lies towards +x (under the patch), so the visible centroid moves to −x.
    assert offset[0] < -0.3
    assert np.hypot(*offset) < CAMERA.radius_px(0.075, pose.ball_m)


def test_thresholds_are_validated():
    with pytest.raises(ValueError):
        VisionThresholds(min_brightness=300)
    with pytest.raises(ValueError):
        VisionThresholds(ball_margin=0)

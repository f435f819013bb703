"""Pinhole geometry of the overhead camera: world metres to image pixels."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Height of the camera above the plane of the attachment point (paper, section 2).
CAMERA_HEIGHT_M = 1.380
DEFAULT_WIDTH_PX = 160
DEFAULT_HEIGHT_PX = 120
# Calibrated so that the high steady orbit under a1 reads about 28 px, the scale of the
# paper's Table 1: H_hi = 27.45 px at 160 px over 20 seeds (docs/calibration.md).
DEFAULT_FOCAL_PX = 163.0


@dataclass(frozen=True)
class PinholeCamera:
    """A camera looking straight down (−z) from `position_m`; image x = world x, y = −world y."""

    position_m: tuple[float, float, float]
    focal_px: float = DEFAULT_FOCAL_PX
    width_px: int = DEFAULT_WIDTH_PX
    height_px: int = DEFAULT_HEIGHT_PX

    def __post_init__(self) -> None:
        if self.focal_px <= 0 or self.width_px <= 0 or self.height_px <= 0:
            raise ValueError("focal length and resolution must be positive")

    @property
    def principal_point_px(self) -> tuple[float, float]:
        return (self.width_px - 1) / 2.0, (self.height_px - 1) / 2.0

    def depth_m(self, points_m: np.ndarray) -> np.ndarray:
        """Distance along the optical axis; shape (...,) for points of shape (..., 3)."""
        return self.position_m[2] - np.asarray(points_m, dtype=float)[..., 2]

    def project(self, points_m: np.ndarray) -> np.ndarray:
        """Pixel coordinates (..., 2) of world points (..., 3) in metres."""
        p = np.asarray(points_m, dtype=float)
        depth = self.depth_m(p)
        cx, cy = self.principal_point_px
        u = cx + self.focal_px * (p[..., 0] - self.position_m[0]) / depth
        v = cy - self.focal_px * (p[..., 1] - self.position_m[1]) / depth
        return np.stack([u, v], axis=-1)

    def radius_px(self, radius_m: float, points_m: np.ndarray) -> np.ndarray:
        """Apparent radius in pixels of a sphere of `radius_m` centred at the points."""
        return self.focal_px * radius_m / self.depth_m(points_m)

    def geometric_h_px(self, ball_m: np.ndarray, attachment_m: np.ndarray) -> np.ndarray:
        """H as a perfect detector would see it: projected ball centre to attachment point."""
        return np.linalg.norm(self.project(ball_m) - self.project(attachment_m), axis=-1)

"""The simulated overhead camera: renders the rig's pose into a BGR frame with OpenCV."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from hardware.sim.projection import PinholeCamera
from hardware.sim.world import RigPose

SUBPIXEL_BITS = 4
SUBPIXEL = 1 << SUBPIXEL_BITS
NOISE_BANK_SIZE = 16

BGR = tuple[int, int, int]
_SQUARE = ((1, 1), (1, -1), (-1, -1), (-1, 1))


@dataclass(frozen=True)
class SceneStyle:
    """Colours (BGR) and sizes of what the camera sees; ball and patch painted as in the paper."""

    ball_bgr: BGR = (40, 230, 190)  # bright yellow, green a little above red
    patch_bgr: BGR = (200, 90, 250)  # bright pink, red well above green
    link_1_bgr: BGR = (55, 55, 60)
    link_2_bgr: BGR = (95, 95, 100)
    tube_bgr: BGR = (35, 35, 35)
    desk_bgr: BGR = (60, 85, 112)  # a brown desk, darker than the brightness threshold
    ball_radius_m: float = 0.075
    patch_side_m: float = 0.05
    link_width_m: float = 0.025
    tube_width_m: float = 0.012
    noise_std: float = 3.0


def _desk_background(width: int, height: int, style: SceneStyle) -> np.ndarray:
    """A desk with a lighting gradient and a faint wood grain, computed once."""
    y, x = np.mgrid[0:height, 0:width].astype(np.float32)
    gradient = 18.0 * (x / width - 0.5) + 12.0 * (y / height - 0.5)
    grain = 5.0 * np.sin(x / 7.0 + 3.0 * np.sin(y / 23.0))
    shade = (gradient + grain)[..., None]
    return np.clip(np.array(style.desk_bgr, np.float32) + shade, 0, 255).astype(np.uint8)


class SimCameraRenderer:
    """Draws the scene in depth order (lowest first), so the arm occludes the ball beneath it."""

    def __init__(
        self, camera: PinholeCamera, seed: int = 0, style: SceneStyle | None = None
    ) -> None:
        self.camera = camera
        self.style = style or SceneStyle()
        self._rng = np.random.default_rng(seed)
        self._background = _desk_background(camera.width_px, camera.height_px, self.style)
        shape = (NOISE_BANK_SIZE, camera.height_px, camera.width_px, 3)
        noise = self._rng.normal(0.0, self.style.noise_std, size=shape)
        self._noise_up = np.clip(noise, 0, 255).astype(np.uint8)
        self._noise_down = np.clip(-noise, 0, 255).astype(np.uint8)

    def render(self, pose: RigPose) -> np.ndarray:
        """A BGR uint8 frame of the rig in `pose`, with sensor noise."""
        image = self._background.copy()
        style = self.style
        self._draw_ball(image, pose.ball_m)
        self._draw_bar(
            image, pose.attachment_m, pose.tube_end_m, style.tube_width_m, style.tube_bgr
        )
        self._draw_bar(
            image, pose.elbow_low_m, pose.attachment_m, style.link_width_m, style.link_2_bgr
        )
        self._draw_patch(image, pose)
        self._draw_bar(image, pose.shoulder_m, pose.elbow_m, style.link_width_m, style.link_1_bgr)
        k = int(self._rng.integers(NOISE_BANK_SIZE))
        cv2.add(image, self._noise_up[k], dst=image)
        cv2.subtract(image, self._noise_down[k], dst=image)
        return image

    def _fixed(self, points_px: np.ndarray) -> np.ndarray:
        return np.round(points_px * SUBPIXEL).astype(np.int32)

    def _draw_ball(self, image: np.ndarray, ball_m: np.ndarray) -> None:
        """A shaded disc: darker rim, lighter towards the light (upper left); all shades stay
        within the ball's colour class so the mask is the whole visible disc."""
        center = self.camera.project(ball_m)
        radius = float(self.camera.radius_px(self.style.ball_radius_m, ball_m))
        base = np.array(self.style.ball_bgr, dtype=float)
        for scale, shrink, shift in ((0.82, 1.0, 0.0), (0.92, 0.72, 0.15), (1.0, 0.42, 0.28)):
            c = center - shift * radius
            cv2.circle(
                image,
                tuple(int(v) for v in self._fixed(c)),
                round(shrink * radius * SUBPIXEL),
                tuple(int(v) for v in base * scale),
                thickness=-1,
                lineType=cv2.LINE_AA,
                shift=SUBPIXEL_BITS,
            )

    def _draw_polygon(self, image: np.ndarray, corners_m: np.ndarray, bgr: BGR) -> None:
        pts = self._fixed(self.camera.project(corners_m))
        cv2.fillConvexPoly(image, pts, bgr, lineType=cv2.LINE_AA, shift=SUBPIXEL_BITS)

    def _draw_bar(
        self, image: np.ndarray, start_m: np.ndarray, end_m: np.ndarray, width_m: float, bgr: BGR
    ) -> None:
        """A bar of `width_m` between two points, widened across its horizontal direction."""
        axis = np.asarray(end_m, float) - np.asarray(start_m, float)
        across = np.array([-axis[1], axis[0], 0.0])
        norm = np.linalg.norm(across)
        across = np.array([1.0, 0.0, 0.0]) if norm < 1e-9 else across / norm
        half = 0.5 * width_m * across
        corners = np.array([start_m + half, end_m + half, end_m - half, start_m - half])
        self._draw_polygon(image, corners, bgr)

    def _draw_patch(self, image: np.ndarray, pose: RigPose) -> None:
        """A square patch centred at the attachment point, aligned with link 2."""
        along = pose.attachment_m - pose.elbow_low_m
        along = np.array([along[0], along[1], 0.0]) / max(np.hypot(along[0], along[1]), 1e-9)
        across = np.array([-along[1], along[0], 0.0])
        h = 0.5 * self.style.patch_side_m
        c = pose.attachment_m
        corners = np.array([c + h * (s1 * along + s2 * across) for s1, s2 in _SQUARE])
        self._draw_polygon(image, corners, self.style.patch_bgr)

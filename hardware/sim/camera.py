"""The simulated overhead camera: renders the rig's pose into a BGR frame with OpenCV."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from hardware.sim.projection import PinholeCamera
from hardware.sim.world import Point3, RigPose

SUBPIXEL_BITS = 4
SUBPIXEL = 1 << SUBPIXEL_BITS
NOISE_BANK_SIZE = 16
NOISE_DRAWS = 256  # noise choices drawn at a time (the same stream as one at a time)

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
        self._principal = camera.principal_point_px
        self._choices: list[int] = []
        base = np.array(self.style.ball_bgr, dtype=float)
        self._ball_shades = [
            (tuple(int(c) for c in base * scale), shrink, shift)
            for scale, shrink, shift in ((0.82, 1.0, 0.0), (0.92, 0.72, 0.15), (1.0, 0.42, 0.28))
        ]

    def render(self, pose: RigPose) -> np.ndarray:
        """A BGR uint8 frame of the rig in `pose`, with sensor noise."""
        return self._with_noise(self._scene(pose))

    def render_exposure(self, poses: Sequence[RigPose]) -> np.ndarray:
        """A frame exposed while the rig passed through `poses` (evenly spaced in time): the mean
        of their scenes, so a moving ball is smeared along its path (motion blur), then one
        frame's sensor noise."""
        if len(poses) == 1:
            return self.render(poses[0])
        scenes = np.stack([self._scene(pose) for pose in poses])
        return self._with_noise(np.rint(scenes.mean(axis=0, dtype=np.float32)).astype(np.uint8))

    def _scene(self, pose: RigPose) -> np.ndarray:
        """The rig in `pose` drawn on the desk, without noise."""
        image = self._background.copy()
        style = self.style
        attachment, elbow_low = pose.attachment_m, pose.elbow_low_m
        self._draw_ball(image, pose.ball_m)
        bars = (
            (attachment, pose.tube_end_m, style.tube_width_m),
            (elbow_low, attachment, style.link_width_m),
            (pose.shoulder_m, pose.elbow_m, style.link_width_m),
        )
        tube, link_2, link_1 = (_bar_corners(*bar) for bar in bars)
        # Drawn lowest first, so the arm hides the ball.
        polygons = (tube, link_2, _patch_corners(attachment, elbow_low, style.patch_side_m), link_1)
        colours = (style.tube_bgr, style.link_2_bgr, style.patch_bgr, style.link_1_bgr)
        for points, bgr in zip(self._to_subpixel(polygons), colours, strict=True):
            cv2.fillConvexPoly(image, points, bgr, cv2.LINE_AA, SUBPIXEL_BITS)
        return image

    def _with_noise(self, image: np.ndarray) -> np.ndarray:
        k = self._next_noise()
        cv2.add(image, self._noise_up[k], dst=image)
        cv2.subtract(image, self._noise_down[k], dst=image)
        return image

    def _next_noise(self) -> int:
        """Which noise frame this render adds, drawn from the seeded stream in blocks."""
        if not self._choices:
            self._choices = self._rng.integers(NOISE_BANK_SIZE, size=NOISE_DRAWS).tolist()[::-1]
        return self._choices.pop()

    def _to_px(self, point_m: Point3) -> tuple[float, float, float]:
        """(u, v, depth) of one point; plain floats, since numpy is slow on 3-vectors."""
        cx, cy = self._principal
        px, py, pz = self.camera.position_m
        depth = pz - point_m[2]
        scale = self.camera.focal_px / depth
        return cx + scale * (point_m[0] - px), cy - scale * (point_m[1] - py), depth

    def _to_subpixel(self, polygons: Sequence[Sequence[Point3]]) -> np.ndarray:
        """Every corner of polygons of equal size projected at once, in 1/SUBPIXEL px, int32
        (polygons, corners, 2); `_to_px`'s arithmetic inlined, a call per corner being most of
        the cost."""
        cx, cy = self._principal
        px, py, pz = self.camera.position_m
        focal = self.camera.focal_px
        flat = []
        for polygon in polygons:
            for x, y, z in polygon:
                scale = focal / (pz - z)
                flat.append(round((cx + scale * (x - px)) * SUBPIXEL))
                flat.append(round((cy - scale * (y - py)) * SUBPIXEL))
        return np.array(flat, np.int32).reshape(len(polygons), -1, 2)

    def _draw_ball(self, image: np.ndarray, ball_m: Point3) -> None:
        """A shaded disc: darker rim, lighter towards the light (upper left); all shades stay
        within the ball's colour class so the mask is the whole visible disc."""
        u, v, depth = self._to_px(ball_m)
        radius = self.camera.focal_px * self.style.ball_radius_m / depth
        for bgr, shrink, shift in self._ball_shades:
            cv2.circle(  # arguments by position: OpenCV parses keywords more slowly
                image,
                (round((u - shift * radius) * SUBPIXEL), round((v - shift * radius) * SUBPIXEL)),
                round(shrink * radius * SUBPIXEL),
                bgr,
                -1,  # thickness: filled
                cv2.LINE_AA,
                SUBPIXEL_BITS,
            )


def _bar_corners(start_m: Point3, end_m: Point3, width_m: float) -> tuple[Point3, ...]:
    """A bar of `width_m` between two points, widened across its horizontal direction."""
    sx, sy, sz = start_m
    ex, ey, ez = end_m
    length = math.hypot(ex - sx, ey - sy)
    ax, ay = ((sy - ey) / length, (ex - sx) / length) if length > 1e-9 else (1.0, 0.0)
    hx, hy = 0.5 * width_m * ax, 0.5 * width_m * ay
    return (
        [sx + hx, sy + hy, sz],
        [ex + hx, ey + hy, ez],
        [ex - hx, ey - hy, ez],
        [sx - hx, sy - hy, sz],
    )


def _patch_corners(attachment_m: Point3, elbow_low_m: Point3, side_m: float) -> list[Point3]:
    """A square patch centred at the attachment point, aligned with link 2."""
    cx, cy, cz = attachment_m
    dx, dy = cx - elbow_low_m[0], cy - elbow_low_m[1]
    norm = max(math.hypot(dx, dy), 1e-9)
    h = 0.5 * side_m
    ax, ay = h * dx / norm, h * dy / norm
    return [[cx + s1 * ax - s2 * ay, cy + s1 * ay + s2 * ax, cz] for s1, s2 in _SQUARE]

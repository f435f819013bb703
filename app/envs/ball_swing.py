"""`BallSwing-v0`: the simulated rig as a Gymnasium environment, one step per revolution.

The environment drives the same `ControlLoop`, vision and simulated rig as the server. The loop
asks its program for an action at each revolution boundary, on the boundary's own tick, while an
agent answers only after it has seen the revolution's features. So the loop runs on a thread of
its own, and its program hands the features over and waits for the agent's action: simulated
time stands still while the agent thinks, and the loop code is not changed for the agent's sake.
"""

from __future__ import annotations

import dataclasses
import math
import queue
import threading
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar, Literal

import cv2
import gymnasium as gym
import numpy as np

from app.control.programs import ACTION_NAMES, Mode
from app.rig.simulate import SimSession, sim_session
from app.vision.annotate import draw_detection
from app.vision.features import FEATURE_NAMES, RevolutionFeatures
from hardware.sim.params import SimParams
from hardware.sim.rig import SimCameraSettings

DEFAULT_FEATURES = ("h_bar", "h_std")
DEFAULT_EPISODE_REVOLUTIONS = 200
# Bounds of the features an observation may hold; any other feature is unbounded. H and its
# spread are pixel distances within the 160 × 120 image, the phase is a cosine or sine.
IMAGE_DIAGONAL_PX = math.hypot(160, 120)
FEATURE_BOUNDS = {
    "h_bar": (0.0, IMAGE_DIAGONAL_PX),
    "h_std": (0.0, IMAGE_DIAGONAL_PX),
    "phase_cos": (-1.0, 1.0),
    "phase_sin": (-1.0, 1.0),
    "prev_action": (0.0, 1.0),
}
_END = None


class _AgentProgram:
    """A program whose every decision comes from the agent: it hands the loop thread's view of
    the finished revolution to the environment and blocks until the agent's action arrives."""

    mode = Mode.EVALUATION
    label = "gymnasium agent"
    planned_revolutions = None

    def __init__(self) -> None:
        self.finished: queue.SimpleQueue[RevolutionFeatures | Exception] = queue.SimpleQueue()
        self.actions: queue.SimpleQueue[str | None] = queue.SimpleQueue()

    def next_action(self, last: RevolutionFeatures) -> str | None:
        self.finished.put(last)
        return self.actions.get()


class BallSwingEnv(gym.Env):
    """Swing the ball high at little cost: a0 (hold) or a1 (ellipse) once per revolution.

    Observations are the finished revolution's features (`features`, H̄ first) or, with
    `obs_type="pixels"`, its last camera frame (RGB, 120 × 160 × 3). The reward of a step is
    H̄′ − α·C(a), the paper's per-revolution performance; an episode is truncated after
    `max_revolutions`. `rig_params` overrides fields of `SimParams`. `reset(seed=…)` returns
    the ball to rest on a rig seeded from the environment's random generator.
    """

    # One rendered frame per step, and a step is a revolution of 8 × 90 ms.
    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 1.0 / 0.72}

    def __init__(
        self,
        features: Sequence[str] = DEFAULT_FEATURES,
        obs_type: Literal["features", "pixels"] = "features",
        alpha: float = 1.0,
        max_revolutions: int = DEFAULT_EPISODE_REVOLUTIONS,
        rig_params: Mapping[str, Any] | None = None,
        render_mode: Literal["rgb_array"] | None = None,
    ) -> None:
        if obs_type not in ("features", "pixels"):
            raise ValueError(f"obs_type must be 'features' or 'pixels', got {obs_type!r}")
        if not math.isfinite(alpha) or alpha < 0:
            raise ValueError(f"alpha must be finite and >= 0, got {alpha}")
        if max_revolutions < 1:
            raise ValueError(f"max_revolutions must be at least 1, got {max_revolutions}")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.feature_names = tuple(features)
        unknown = set(self.feature_names) - set(FEATURE_NAMES)
        if not self.feature_names or unknown:
            raise ValueError(f"unknown features {sorted(unknown)}; known: {FEATURE_NAMES}")
        self.obs_type = obs_type
        self.alpha = float(alpha)
        self.max_revolutions = max_revolutions
        self.render_mode = render_mode
        self.params = dataclasses.replace(SimParams(), **dict(rig_params or {}))
        self.action_space = gym.spaces.Discrete(len(ACTION_NAMES))
        self.observation_space = self._observation_space()
        self._session: SimSession | None = None
        self._program: _AgentProgram | None = None
        self._thread: threading.Thread | None = None
        self._revolutions = 0

    def _observation_space(self) -> gym.spaces.Box:
        if self.obs_type == "pixels":
            camera = SimCameraSettings()
            shape = (camera.height_px, camera.width_px, 3)
            return gym.spaces.Box(0, 255, shape=shape, dtype=np.uint8)
        bounds = [FEATURE_BOUNDS.get(name, (-np.inf, np.inf)) for name in self.feature_names]
        low, high = (np.array(b, dtype=np.float32) for b in zip(*bounds, strict=True))
        return gym.spaces.Box(low, high, dtype=np.float32)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self._stop_loop()
        rig_seed = int(self.np_random.integers(2**31 - 1))
        self._session = sim_session(seed=rig_seed, params=self.params)
        self._program = _AgentProgram()
        self._thread = threading.Thread(target=self._run_loop, name="ball-swing-loop", daemon=True)
        self._thread.start()
        self._revolutions = 0
        at_rest = self._next_features()
        return self._observation(at_rest), {"rig_seed": rig_seed, **self._info(at_rest)}

    def step(self, action: int) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._program is None:
            raise RuntimeError("call reset() before step()")
        if not self.action_space.contains(action):
            raise ValueError(f"action must be one of {list(range(self.action_space.n))}")
        name = ACTION_NAMES[int(action)]
        self._program.actions.put(name)
        features = self._next_features()
        self._revolutions += 1
        cost = self._session.loop.actions[name].cost
        h_bar = features.h_bar if math.isfinite(features.h_bar) else 0.0
        reward = h_bar - self.alpha * cost
        truncated = self._revolutions >= self.max_revolutions
        info = {"cost": cost, **self._info(features)}
        return self._observation(features), float(reward), False, truncated, info

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array" or self._session is None:
            return None
        loop = self._session.loop
        image = loop.last_frame.image.copy()
        draw_detection(image, loop.last_detection)
        return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)

    def close(self) -> None:
        self._stop_loop()
        super().close()

    def _observation(self, features: RevolutionFeatures) -> np.ndarray:
        if self.obs_type == "pixels":
            return cv2.cvtColor(self._session.loop.last_frame.image, cv2.COLOR_BGR2RGB)
        vector = np.nan_to_num(np.array(features.vector(self.feature_names), dtype=np.float32))
        return np.clip(vector, self.observation_space.low, self.observation_space.high)

    def _run_loop(self) -> None:
        """The loop thread: the episode's program to its end; a failure ends the episode."""
        try:
            self._session.run(self._program)
        except Exception as error:
            self._program.finished.put(error)
            raise

    def _next_features(self) -> RevolutionFeatures:
        """The features of the revolution the loop just finished (the loop thread then waits)."""
        features = self._program.finished.get()
        if isinstance(features, Exception):
            self._thread = None
            raise RuntimeError(f"the simulated rig failed: {features}") from features
        return features

    @staticmethod
    def _info(features: RevolutionFeatures) -> dict[str, Any]:
        return {"valid": features.valid, "h_bar": features.h_bar}

    def _stop_loop(self) -> None:
        """End the running episode's program; the loop thread returns once it has ended."""
        if self._thread is not None:
            self._program.actions.put(_END)
            self._thread.join()
        self._thread = self._program = self._session = None

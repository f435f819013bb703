"""BallSwing-v0: a Gymnasium environment that drives the real loop on the simulated rig."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from app.envs import BALL_SWING_ID, BallSwingEnv

MAKE_ID = f"app.envs:{BALL_SWING_ID}"


def rollout(env: gym.Env, seed: int, actions: list[int]) -> list[tuple]:
    obs, _ = env.reset(seed=seed)
    steps = [(obs.tolist(), None)]
    for action in actions:
        obs, reward, _, _, _ = env.step(action)
        steps.append((obs.tolist(), reward))
    return steps


def test_gymnasium_makes_it_by_id_with_its_keyword_arguments():
    env = gym.make(MAKE_ID, alpha=2.0, max_revolutions=3)
    assert env.spec.id == BALL_SWING_ID
    assert env.action_space == gym.spaces.Discrete(2)
    assert env.observation_space.shape == (2,)
    env.reset(seed=0)
    truncated = [env.step(1)[3] for _ in range(3)]
    assert truncated == [False, False, True]
    env.close()


@pytest.mark.parametrize(
    "kwargs",
    [{}, {"obs_type": "pixels"}, {"features": ("h_bar",), "render_mode": "rgb_array"}],
    ids=["features", "pixels", "h_bar-rendered"],
)
def test_the_gymnasium_checker_passes(kwargs):
    env = gym.make(MAKE_ID, max_revolutions=20, **kwargs).unwrapped
    check_env(env, skip_render_check=kwargs.get("render_mode") is None)
    env.close()


def test_a_seeded_episode_repeats_step_for_step():
    actions = [1] * 6 + [0, 0, 1, 0, 1, 1]
    first, second = BallSwingEnv(), BallSwingEnv()
    assert rollout(first, 11, actions) == rollout(second, 11, actions)
    assert rollout(first, 12, actions) != rollout(second, 11, actions)
    first.close()
    second.close()


def test_the_reward_is_the_papers_performance_and_a1_lifts_the_ball():
    env = BallSwingEnv(alpha=1.0)
    obs, info = env.reset(seed=4)
    assert info["h_bar"] < 5.0  # at rest
    for _ in range(12):
        obs, reward, _, _, info = env.step(1)
        assert reward == pytest.approx(info["h_bar"] - 1.0 * 5.0)
    assert obs[0] > 0.85 * 28.0  # the high orbit after a dozen revolutions of a1
    obs, reward, _, _, info = env.step(0)
    assert info["cost"] == 0.0 and reward == pytest.approx(info["h_bar"])
    env.close()


def test_reset_returns_the_ball_to_rest():
    env = BallSwingEnv()
    env.reset(seed=5)
    for _ in range(15):
        high, *_ = env.step(1)
    rest, _ = env.reset(seed=5)
    assert high[0] > 20.0 and rest[0] < 5.0
    env.close()


def test_pixel_observations_and_renders_are_the_camera_frame():
    env = BallSwingEnv(obs_type="pixels", render_mode="rgb_array")
    obs, _ = env.reset(seed=2)
    frame = env.render()
    assert obs.shape == (120, 160, 3) and obs.dtype == np.uint8
    assert frame.shape == obs.shape
    assert np.any(frame != obs)  # the detection is drawn on the render only
    env.close()


def test_an_async_vector_of_two_environments_runs():
    envs = gym.vector.AsyncVectorEnv([lambda: gym.make(MAKE_ID, max_revolutions=5)] * 2)
    obs, _ = envs.reset(seed=[1, 2])
    assert obs.shape == (2, 2)
    for _ in range(6):
        obs, rewards, terminated, _, _ = envs.step(np.array([1, 0]))
    assert rewards.shape == (2,) and not terminated.any()
    envs.close()


def test_bad_arguments_are_refused_naming_them():
    with pytest.raises(ValueError, match="obs_type"):
        BallSwingEnv(obs_type="depth")
    with pytest.raises(ValueError, match="unknown features"):
        BallSwingEnv(features=("h_bar", "spin"))
    with pytest.raises(ValueError, match="alpha"):
        BallSwingEnv(alpha=-1.0)
    with pytest.raises(TypeError):
        BallSwingEnv(rig_params={"no_such_parameter": 1})

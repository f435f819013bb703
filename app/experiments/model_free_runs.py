"""Model-free learners on BallSwing-v0, one learning run per seed, with a greedy snapshot of the
learner at each of a list of revolutions of experience (the sample-efficiency experiment).

The learners meet the rig only through the Gymnasium environment, in episodes of
EPISODE_REVOLUTIONS revolutions from rest (the length of an evaluation), and learn on-line with
reward H̄′ − α·C(a). The tabular learner's grounding and the tile coder's box are taken from the
seed's first two probing runs, the data of the paper's model-based learner; those revolutions are
given to them free, not counted as their experience.
"""

from __future__ import annotations

import io
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from app.control.schedules import probing_run
from app.envs import BallSwingEnv
from app.experiments.dataset import transitions_from_revolutions
from app.experiments.learner_settings import UNTUNED, LearnerSettings
from app.experiments.runs import explore_run, run_seed
from app.learning.fit import PAPER_N_INIT
from app.learning.grounding import GroundingMethod, ground
from app.learning.model_free import DifferentialQLearning, TileCodedQLearning, TileCoder
from app.learning.policies import Policy, TablePolicy
from app.learning.transitions import TransitionSet

EPISODE_REVOLUTIONS = 1000
# The rig seeds of a learner's episodes come from this run of its seed (explorations use 0, 1, …
# and evaluations 100).
LEARNING_RUN = 200
GROUNDING_RUNS = 2
# PPO's rollout: 100 steps divide every snapshot of the sample-efficiency grid, so a snapshot is
# taken after exactly its revolutions (SB3's default 2048 would overshoot 100 and 300 by far).
PPO_ROLLOUT = 100
PPO_BATCH = 50


@dataclass(frozen=True, eq=False)
class TileCodedPolicy:
    """The greedy action of frozen tile-coded action values."""

    coder: TileCoder
    weights: np.ndarray
    features: tuple[str, ...]

    def decide(self, features: np.ndarray) -> int:
        values = self.weights[:, self.coder.active(np.asarray(features, dtype=float))].sum(axis=1)
        return int(np.argmax(values))


@dataclass(frozen=True, eq=False)
class PPOPolicy:
    """A PPO network's deterministic action on observations normalised as in training."""

    network: Any
    mean: np.ndarray
    var: np.ndarray
    clip: float
    epsilon: float
    features: tuple[str, ...]

    def decide(self, features: np.ndarray) -> int:
        scaled = (np.asarray(features, dtype=np.float32) - self.mean) / np.sqrt(
            self.var + self.epsilon
        )
        obs = np.clip(scaled, -self.clip, self.clip)
        action, _ = self.network.predict(obs, deterministic=True)
        return int(action)


class Trajectory:
    """What an on-line learner met, revolution by revolution: the data its ε-greedy exploration
    gathered, kept for a batch learner to learn from. A row is valid where both the revolution
    it starts from and its own were measured (the environment's observation of an unmeasured
    one is zeros)."""

    def __init__(self) -> None:
        self._rows: list[tuple] = []
        self._episode = -1
        self._index = 0
        self._last: tuple[np.ndarray, bool] | None = None

    def reset(self, obs: np.ndarray, info: dict[str, Any]) -> None:
        self._episode += 1
        self._index = 0
        self._last = (np.asarray(obs, dtype=float), bool(info["valid"]))

    def step(self, action: int, obs: np.ndarray, info: dict[str, Any]) -> None:
        start, start_valid = self._last
        following = np.asarray(obs, dtype=float)
        valid = start_valid and bool(info["valid"])
        run, index = self._episode, self._index
        self._rows.append((start, action, following, info["cost"], run, index, valid))
        self._index += 1
        self._last = (following, bool(info["valid"]))

    def transitions(self, revolutions: int) -> TransitionSet:
        """The first `revolutions` transitions."""
        rows = self._rows[:revolutions]
        columns = [np.array(column) for column in zip(*rows, strict=True)]
        return TransitionSet(*columns[:-1], valid=columns[-1].astype(bool))


def grounding_sample(columns: Sequence[str], seed: int, k_max: int) -> TransitionSet:
    """The seed's first two probing runs (the paper's ≈ 530 revolutions) with these columns."""
    actions = probing_run(range(1, k_max + 1))
    runs = [explore_run(actions, seed, run) for run in range(GROUNDING_RUNS)]
    return transitions_from_revolutions(runs, columns)


def learn_with_snapshots(
    learner: str,
    columns: tuple[str, ...],
    grounding: GroundingMethod,
    n_states: int,
    alpha: float,
    seed: int,
    snapshots: Sequence[int],
    k_max: int,
    settings: LearnerSettings = UNTUNED,
) -> list[tuple[int, Policy]]:
    """(experience, greedy policy) at each snapshot of one learning run of `snapshots[-1]`
    revolutions; `learner` is "q_learning", "tile_q" or "ppo", with its `settings`."""
    env = BallSwingEnv(features=columns, alpha=alpha, max_revolutions=EPISODE_REVOLUTIONS)
    try:
        if learner == "ppo":
            return _ppo(env, columns, seed, snapshots, settings)
        sample = grounding_sample(columns, seed, k_max)
        if learner == "q_learning":
            return _tabular(env, sample, columns, grounding, n_states, seed, snapshots, settings)
        if learner == "tile_q":
            return _tile_coded(env, sample, columns, seed, snapshots, settings)
        raise ValueError(f"unknown model-free learner {learner!r}")
    finally:
        env.close()


def epsilon_greedy_trajectory(
    columns: tuple[str, ...],
    grounding: GroundingMethod,
    n_states: int,
    alpha: float,
    seed: int,
    revolutions: int,
    k_max: int,
    settings: LearnerSettings = UNTUNED,
) -> Trajectory:
    """The first `revolutions` of the tabular Q-learner's run of `learn_with_snapshots` (the
    same run: its ε-greedy actions, episodes and rigs, its `settings`), observing `columns`."""
    env = BallSwingEnv(features=columns, alpha=alpha, max_revolutions=EPISODE_REVOLUTIONS)
    trajectory = Trajectory()
    try:
        sample = grounding_sample(columns, seed, k_max)
        _tabular(
            env, sample, columns, grounding, n_states, seed, [revolutions], settings, trajectory
        )
    finally:
        env.close()
    return trajectory


def _tabular(env, sample, columns, grounding, n_states, seed, snapshots, settings, trajectory=None):
    """Differential Q-learning on the model-based learner's grounding of the sample."""
    usable = sample.usable()
    exact = columns.index("prev_action") if "prev_action" in columns else None
    states = ground(sample.start[usable], n_states, grounding, 0, PAPER_N_INIT, exact)
    agent = DifferentialQLearning(
        n_states=states.n_states, random_state=seed, **settings.q_learning.learner_kwargs()
    )
    return _td_run(
        env,
        agent,
        lambda obs: int(states.assign(obs.reshape(1, -1))[0]),
        lambda: TablePolicy(states, agent.greedy(), columns),
        seed,
        snapshots,
        trajectory,
    )


def _tile_coded(env, sample, columns, seed, snapshots, settings):
    """Tile-coded differential Q-learning over the box the sample's features span."""
    usable = sample.features[sample.usable()]
    low, high = usable.min(axis=0), usable.max(axis=0)
    high = np.where(high > low, high, low + 1.0)
    tile = settings.tile_q
    coder = TileCoder(tuple(low), tuple(high), tile.tiles_per_dim, tile.n_tilings)
    agent = TileCodedQLearning(coder=coder, random_state=seed, **tile.learner_kwargs())
    return _td_run(
        env,
        agent,
        lambda obs: np.asarray(obs, dtype=float),
        lambda: TileCodedPolicy(coder, agent.weights.copy(), columns),
        seed,
        snapshots,
    )


def _td_run(
    env: BallSwingEnv,
    agent: DifferentialQLearning | TileCodedQLearning,
    encode: Callable[[np.ndarray], Any],
    snapshot: Callable[[], Policy],
    seed: int,
    snapshots: Sequence[int],
    trajectory: Trajectory | None = None,
) -> list[tuple[int, Policy]]:
    """Learn on-line for snapshots[-1] revolutions; no update crosses an episode's end. Every
    revolution goes to `trajectory` too, if one is given."""
    wanted, taken = set(snapshots), []
    obs, info = env.reset(seed=run_seed(seed, LEARNING_RUN))
    if trajectory is not None:
        trajectory.reset(obs, info)
    state = encode(obs)
    for revolution in range(1, max(snapshots) + 1):
        action = agent.act(state)
        obs, reward, _, truncated, info = env.step(action)
        if trajectory is not None:
            trajectory.step(action, obs, info)
        following = encode(obs)
        agent.update(state, action, reward, following)
        state = following
        if truncated:
            obs, info = env.reset()
            if trajectory is not None:
                trajectory.reset(obs, info)
            state = encode(obs)
        if revolution in wanted:
            taken.append((revolution, snapshot()))
    return taken


def _ppo(env, columns, seed, snapshots, settings):
    """PPO (Stable-Baselines3, MlpPolicy) with normalised observations and rewards."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    torch.set_num_threads(1)  # one study task per core
    vector = VecNormalize(DummyVecEnv([lambda: env]), gamma=settings.ppo.gamma)
    vector.seed(run_seed(seed, LEARNING_RUN))
    model = PPO(
        "MlpPolicy",
        vector,
        n_steps=PPO_ROLLOUT,
        batch_size=PPO_BATCH,
        learning_rate=settings.ppo.learning_rate,
        gamma=settings.ppo.gamma,
        ent_coef=settings.ppo.ent_coef,
        n_epochs=settings.ppo.n_epochs,
        seed=seed,
        device="cpu",
        verbose=0,
    )
    taken = []
    for experience in sorted(snapshots):
        model.learn(experience - model.num_timesteps, reset_num_timesteps=False)
        stats = vector.obs_rms
        frozen = io.BytesIO()  # a copy of the network as it is now (deepcopy refuses one)
        model.save(frozen)
        frozen.seek(0)
        policy = PPOPolicy(
            PPO.load(frozen, device="cpu").policy,
            stats.mean.astype(np.float32),
            stats.var.astype(np.float32),
            vector.clip_obs,
            vector.epsilon,
            columns,
        )
        taken.append((model.num_timesteps, policy))
    return taken

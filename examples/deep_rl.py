"""PPO (Stable-Baselines3) on BallSwing-v0, once, against the best fixed threshold on H̄.

Needs the optional extra: `pip install -e '.[rl]'` (PyTorch's CPU build and Stable-Baselines3);
not part of `make test`. Run: python examples/deep_rl.py --steps 100000 --out ppo.json
PPO trains on (H̄, std of H) with α = 1. At each checkpoint its greedy policy runs 1000
revolutions from rest on one evaluation rig seed, the same seed on which a sweep of fixed
thresholds runs too (common random numbers), so the two R̄ are compared on equal terms.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from stable_baselines3 import PPO

from app.envs import BallSwingEnv

CHECKPOINTS = (1_000, 3_000, 10_000, 30_000, 100_000)
EVALUATION_REVOLUTIONS = 1000
EVALUATION_SEED = 100
THRESHOLDS_PX = (*np.linspace(24.0, 28.5, 10), np.inf)


def mean_reward(alpha: float, decide: Callable[[np.ndarray], int]) -> float:
    """R̄ of a rule over 1000 revolutions from rest on the evaluation rig."""
    env = BallSwingEnv(alpha=alpha, max_revolutions=EVALUATION_REVOLUTIONS)
    obs, _ = env.reset(seed=EVALUATION_SEED)
    total = 0.0
    for _ in range(EVALUATION_REVOLUTIONS):
        obs, reward, *_ = env.step(decide(obs))
        total += reward
    env.close()
    return total / EVALUATION_REVOLUTIONS


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=CHECKPOINTS[-1])
    parser.add_argument("--alpha", type=float, default=1.0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("ppo.json"))
    args = parser.parse_args()
    started = time.perf_counter()
    fixed = {
        float(t): mean_reward(args.alpha, lambda obs, t=t: int(obs[0] < t)) for t in THRESHOLDS_PX
    }
    best_theta = max(fixed, key=fixed.get)
    print(f"best fixed threshold θ = {best_theta:.2f} px: R̄ {fixed[best_theta]:.2f}", flush=True)
    model = PPO("MlpPolicy", BallSwingEnv(alpha=args.alpha), seed=args.seed, verbose=0)
    results, trained = [], 0
    for checkpoint in (c for c in CHECKPOINTS if c <= args.steps):
        model.learn(checkpoint - trained, reset_num_timesteps=False)
        trained = checkpoint
        r_bar = mean_reward(args.alpha, lambda obs: int(model.predict(obs, deterministic=True)[0]))
        results.append(
            {
                "revolutions": trained,
                "r_bar": r_bar,
                "seconds": round(time.perf_counter() - started),
            }
        )
        print(json.dumps(results[-1]), flush=True)
    document = {
        "learner": "PPO (Stable-Baselines3, MlpPolicy, default hyper-parameters)",
        "alpha": args.alpha,
        "seed": args.seed,
        "best_fixed_threshold": {"theta_px": best_theta, "r_bar": fixed[best_theta]},
        "fixed_thresholds": fixed,
        "checkpoints": results,
    }
    args.out.write_text(json.dumps(document, indent=2))


if __name__ == "__main__":
    main()

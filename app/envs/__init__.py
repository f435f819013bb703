"""Gymnasium environments on the simulated rig; importing this package registers them.

Gymnasium 1.x finds environments of other packages through the `module:id` form of `make`:
`gymnasium.make("app.envs:gyre/BallSwing-v0")` imports this package, which registers the id.
"""

try:
    from gymnasium.envs.registration import register, registry
except ModuleNotFoundError as missing:
    if missing.name != "gymnasium":
        raise
    raise ModuleNotFoundError(
        "Gyre's Gymnasium environment needs the gym extra: pip install 'gyre[gym]'",
        name="gymnasium",
    ) from None

from app.envs.ball_swing import BallSwingEnv

BALL_SWING_ID = "gyre/BallSwing-v0"

if BALL_SWING_ID not in registry:
    register(id=BALL_SWING_ID, entry_point="app.envs.ball_swing:BallSwingEnv")

__all__ = ["BALL_SWING_ID", "BallSwingEnv"]

"""The threshold θ on H̄ where the optimal action changes from a1 to a0 (paper, section 4)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from app.learning.transitions import A0, A1


@dataclass(frozen=True)
class Threshold:
    """θ in px: a1 below, a0 above.

    theta is +∞ when a1 is optimal in every state, −∞ when a0 is, and NaN when the policy is not
    a single threshold (`is_threshold` False: any other action, or a0 below a1 somewhere).
    """

    theta: float
    is_threshold: bool


NO_THRESHOLD = "no single threshold"


def format_theta(theta: float) -> str:
    """θ for people: "∞" / "−∞" (a1 / a0 everywhere), "no single threshold" for NaN, else px."""
    if math.isnan(theta):
        return NO_THRESHOLD
    return "∞" if theta == math.inf else "−∞" if theta == -math.inf else f"{theta:.2f}"


def extract_threshold(h_bar_centers: np.ndarray, policy: np.ndarray) -> Threshold:
    """θ halfway between the H̄ of the two states where the policy switches from a1 to a0.

    h_bar_centers: (S,) H̄ of the state centres (px), ascending; policy: (S,) action per state.
    States with policy −1 (dead ends, no action) are skipped.
    """
    centers = np.asarray(h_bar_centers, dtype=float)
    policy = np.asarray(policy, dtype=int)
    if centers.ndim != 1 or policy.shape != centers.shape:
        raise ValueError(f"need (S,) centres and policy, got {centers.shape} and {policy.shape}")
    if np.any(np.diff(centers) < 0):
        raise ValueError("h_bar_centers must be ascending")
    acting = policy >= 0
    centers, policy = centers[acting], policy[acting]
    if policy.size == 0:
        raise ValueError("the policy has no state with an action")
    n_a1 = int(np.sum(policy == A1))
    if not (np.all(policy[:n_a1] == A1) and np.all(policy[n_a1:] == A0)):
        return Threshold(math.nan, False)
    if n_a1 == policy.size:
        return Threshold(math.inf, True)
    if n_a1 == 0:
        return Threshold(-math.inf, True)
    return Threshold(float((centers[n_a1 - 1] + centers[n_a1]) / 2.0), True)

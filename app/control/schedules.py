"""Exploration schedules: the paper's probing schedule, random, constant, and explicit plans."""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence

import numpy as np

_PLAN_ITEM = re.compile(r"^\s*(?P<action>[A-Za-z]\w*)\s*(?:\*\s*(?P<count>\d+))?\s*$")
# The most revolutions one schedule (or one evaluation) may hold: 20 h of the real rig at 0.72 s
# a revolution, 800 000 recorded frames. Checked before a list of actions is allocated.
MAX_REVOLUTIONS = 100_000


def check_revolutions(total: int, what: str = "schedule") -> None:
    """Refuse a schedule longer than MAX_REVOLUTIONS, before anything of it is built."""
    if total > MAX_REVOLUTIONS:
        raise ValueError(
            f"{what} holds {total} revolutions, more than the maximum of {MAX_REVOLUTIONS}"
        )


def parse_plan(plan: str, known_actions: Iterable[str]) -> list[str]:
    """Expand a plan such as "a1*20,a0*15" into one action name per revolution.

    The total is checked against MAX_REVOLUTIONS while parsing, before anything is expanded.
    """
    known = set(known_actions)
    counts: list[tuple[str, int]] = []
    total = 0
    for item in plan.split(","):
        match = _PLAN_ITEM.match(item)
        if match is None:
            raise ValueError(f"plan item {item!r} is not of the form ACTION or ACTION*COUNT")
        action = match["action"]
        if action not in known:
            raise ValueError(
                f"plan item {item!r}: unknown action {action!r} (known: {sorted(known)})"
            )
        digits = match["count"] or "1"
        # More digits than the maximum has cannot fit; int() of them would be wasted work.
        count = int(digits) if len(digits) <= len(str(MAX_REVOLUTIONS)) else MAX_REVOLUTIONS + 1
        if count < 1:
            raise ValueError(f"plan item {item!r}: count must be at least 1")
        total += count
        check_revolutions(total, "plan")
        counts.append((action, count))
    return [action for action, count in counts for _ in range(count)]


def probing_run(k_values: Sequence[int], rest_revolutions: int = 10) -> list[str]:
    """One run of the paper's probing schedule: a1^k a0^k a1^k a0^rest for each k in turn.

    It brings the ball up, tests how many revolutions of coasting the orbit survives so that as
    many of a1 bring it back, then lets it come to rest before the next, deeper probe.
    """
    if not k_values or min(k_values) < 1:
        raise ValueError("k values must be positive integers")
    run: list[str] = []
    for k in k_values:
        run += ["a1"] * k + ["a0"] * k + ["a1"] * k + ["a0"] * rest_revolutions
    return run


def probing_run_length(k_min: int, k_max: int, rest_revolutions: int = 10) -> int:
    """Revolutions of one probing run for k = k_min..k_max: Σ (3k + rest)."""
    n = k_max - k_min + 1
    return 3 * (k_min + k_max) * n // 2 + rest_revolutions * n


def paper_schedule(runs: int = 2, k_min: int = 1, k_max: int = 10) -> list[list[str]]:
    """The paper's exploration: `runs` runs of the probing schedule for k = k_min..k_max.

    Default two runs of k = 1..10: 530 transitions, the closest this schedule's form comes to the
    paper's 504 (its "six runs" cannot each hold k = 1..10 in 504 transitions).
    """
    if runs < 1 or k_min < 1 or k_max < k_min:
        raise ValueError("need runs >= 1 and 1 <= k_min <= k_max")
    check_revolutions(runs * probing_run_length(k_min, k_max), "paper schedule")
    return [probing_run(range(k_min, k_max + 1)) for _ in range(runs)]


def random_schedule(revolutions: int, p_a1: float = 0.5, seed: int = 0) -> list[str]:
    """Each revolution a1 with probability `p_a1`, else a0 (the paper's biased baseline)."""
    if not 0.0 <= p_a1 <= 1.0:
        raise ValueError(f"p_a1 must be within [0, 1], got {p_a1}")
    if revolutions < 1:
        raise ValueError("revolutions must be at least 1")
    check_revolutions(revolutions, "random schedule")
    draws = np.random.default_rng(seed).random(revolutions) < p_a1
    return ["a1" if d else "a0" for d in draws]


def constant_schedule(action: str, revolutions: int) -> list[str]:
    """The same action for every revolution."""
    if revolutions < 1:
        raise ValueError("revolutions must be at least 1")
    check_revolutions(revolutions, "constant schedule")
    return [action] * revolutions

"""The simulated rig behaves as the paper reports (section 3), measured through camera and vision.

Each claim is checked over 20 seeds of the disturbances and sensor noise. Revolutions are
counted from 1 (the first revolution of the action under test).
"""

import math
from functools import cache

import numpy as np
import pytest

from app.control.programs import Mode, PolicyProgram, ScheduleProgram
from app.control.schedules import paper_schedule
from app.experiments.reproduce import PAPER_TABLE1
from app.learning import ThresholdPolicy
from app.rig.config import RigConfig
from app.rig.simulate import run_programs, sim_session

SEEDS = range(20)
WEAK_A1 = RigConfig().replace("actions", a1_amplitudes_notches=(10, 15))
POLICY_SEEDS = range(10)
POLICY_REVOLUTIONS = 300
PAPER_HIGH_ORBIT_PX = 28.0

pytestmark = pytest.mark.slow


def h_bars(revolutions) -> np.ndarray:
    return np.array([r.features.h_bar if r.features.valid else np.nan for r in revolutions])


@cache
def climb_and_coast(seed: int) -> tuple[float, np.ndarray, np.ndarray]:
    """H̄ at rest, then H̄ of 40 revolutions of a1 from rest and 30 of a0 after them."""
    session = sim_session(seed=seed)
    climb = session.run(ScheduleProgram(["a1"] * 40))
    coast = session.run(ScheduleProgram(["a0"] * 30))
    return climb[0].start.h_bar, h_bars(climb), h_bars(coast)


def high_orbit(seed: int) -> float:
    """H_hi: mean H̄ over revolutions 10–40 of a1."""
    return float(np.nanmean(climb_and_coast(seed)[1][9:40]))


def first_at_or_above(values: np.ndarray, level: float) -> int | None:
    hits = np.flatnonzero(values >= level)
    return int(hits[0]) + 1 if len(hits) else None


def test_a1_lifts_the_ball_to_a_high_steady_orbit_of_about_28_px():
    reached, steady = [], []
    for seed in SEEDS:
        _, climb, _ = climb_and_coast(seed)
        h_hi = high_orbit(seed)
        assert abs(h_hi - PAPER_HIGH_ORBIT_PX) <= 0.15 * PAPER_HIGH_ORBIT_PX, (seed, h_hi)
        first = first_at_or_above(climb, 0.9 * h_hi)
        reached.append(first)
        after = climb[first - 1 :] if first else climb[:0]
        steady.append(np.mean(np.abs(after - h_hi) <= 0.15 * h_hi))
    in_window = [r is not None and 3 <= r <= 6 for r in reached]
    print(f"revolution first at 0.9·H_hi per seed: {reached}")
    print(f"share of revolutions within ±15 % after that, worst seed: {min(steady):.3f}")
    assert np.mean(in_window) >= 0.9
    assert min(steady) >= 0.95


def test_a_weaker_ellipse_never_reaches_the_steady_orbit():
    for seed in SEEDS:
        weak = run_programs([ScheduleProgram(["a1"] * 50)], seed=seed, config=WEAK_A1)
        peak = np.nanmax(h_bars(weak.revolutions))
        assert peak <= 0.7 * high_orbit(seed), (seed, peak, high_orbit(seed))


def test_coasting_from_the_high_orbit_takes_several_revolutions_to_drop():
    drops = []
    for seed in SEEDS:
        h_rest, _, coast = climb_and_coast(seed)
        level = h_rest + 0.2 * (high_orbit(seed) - h_rest)
        below = np.flatnonzero(coast < level)
        drops.append(int(below[0]) + 1 if len(below) else None)
    print(f"revolutions of a0 until H̄ < H_rest + 0.2·(H_hi − H_rest): {drops}")
    assert all(d is not None and 6 <= d <= 14 for d in drops)


def test_a1_is_more_uncertain_than_a0_from_the_same_mid_heights():
    """Figure 2: a0 lowers the orbit consistently, a1's outcome varies much more."""
    after = {"a0": [], "a1": []}
    for seed in range(3):
        h_hi = high_orbit(seed)
        h_rest = climb_and_coast(seed)[0]
        low, high = h_rest + 0.35 * (h_hi - h_rest), h_rest + 0.75 * (h_hi - h_rest)
        programs = [ScheduleProgram(run) for run in paper_schedule(runs=1)]
        for r in run_programs(programs, seed=seed).revolutions:
            if r.valid and low <= r.start.h_bar <= high:
                after[r.action].append(r.features.h_bar - r.start.h_bar)
    spread = {a: float(np.std(v)) for a, v in after.items()}
    print(
        f"spread of the next H̄ from mid heights: a0 {spread['a0']:.2f} px, a1 {spread['a1']:.2f} px"
    )
    assert min(map(len, after.values())) >= 10
    assert spread["a1"] > 1.5 * spread["a0"]


@cache
def under_threshold(seed: int, fraction: float) -> tuple[float, float]:
    """Mean H̄ and C̄ of a1 while the last H̄ < fraction·H_hi, 300 revolutions from rest."""
    session = sim_session(seed=seed)
    policy = ThresholdPolicy(fraction * high_orbit(seed))
    done = session.run(PolicyProgram(policy, POLICY_REVOLUTIONS, mode=Mode.EVALUATION))
    valid = [r for r in done if r.valid]
    return float(np.mean([r.features.h_bar for r in valid])), float(
        np.mean([r.cost for r in valid])
    )


def mean_over_policy_seeds(fraction: float) -> tuple[float, float]:
    h_bar, c_bar = np.mean([under_threshold(seed, fraction) for seed in POLICY_SEEDS], axis=0)
    return float(h_bar), float(c_bar)


def test_a_threshold_near_the_top_of_the_orbit_beats_always_a1_at_alpha_1_and_2():
    """Criterion 5 (docs/calibration.md): θ = 0.96·H_hi pays at α = 1 and, more, at α = 2."""
    h_always, c_always = mean_over_policy_seeds(math.inf)
    h_bar, c_bar = mean_over_policy_seeds(0.96)
    gains = {alpha: (h_bar - alpha * c_bar) - (h_always - alpha * c_always) for alpha in (1, 2)}
    print(f"R gain of θ = 0.96·H_hi over always-a1: {gains}")
    assert c_always == 5.0
    assert gains[1] >= 0.5 and gains[2] >= 2.0


def test_the_papers_alpha_1_threshold_spends_what_its_rig_spent():
    """Criterion 6, the one calibration against Table 1 (the servo gain): under the paper's α = 1
    threshold, as a fraction of its H_hi, our rig spends the paper's C̄ = 3.05 within 5 %."""
    theta, _, paper_c_bar, _, _ = PAPER_TABLE1[1.0]
    _, c_bar = mean_over_policy_seeds(theta / PAPER_TABLE1[0.0][1])
    print(f"C̄ under θ = {theta / PAPER_TABLE1[0.0][1]:.3f}·H_hi: {c_bar:.2f} (paper {paper_c_bar})")
    assert abs(c_bar - paper_c_bar) <= 0.05 * paper_c_bar

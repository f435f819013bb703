"""Measure the simulated rig against the behaviour the paper reports (section 3), over seeds.

Every run goes through the product's control loop on a fresh rig (`app.rig.simulate`), so H̄ is
measured as the product measures it: rendered camera, vision, revolution bookkeeping.

Run: .venv/bin/python benchmarks/calibrate_sim.py [--seeds 20] [--policy-seeds 10]
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from app.control.actions import Ellipse
from app.control.events import RevolutionEvent
from app.control.programs import Mode, PolicyProgram, ScheduleProgram
from app.control.schedules import probing_run
from app.experiments.reproduce import PAPER_TABLE1
from app.learning import Policy, ThresholdPolicy
from app.rig.config import LOOP_PERIOD_S, RigConfig
from app.rig.simulate import SimSession, sim_session
from hardware.interfaces import NEUTRAL_NOTCH
from hardware.sim.params import SimParams
from hardware.sim.world import SimWorld

WEAK_A1 = RigConfig().replace("actions", a1_amplitudes_notches=(10, 15))
HIGH_REVOLUTIONS = slice(9, 40)  # revolutions 10–40 of a1 from rest
CLIMB_REVOLUTIONS = 40
WEAK_REVOLUTIONS = 50
DECAY_REVOLUTIONS = 30
POLICY_REVOLUTIONS = 300
# Table 1 rows α = 1, 2 over the paper's H_hi (its α = 0 row): θ, H̄ and the C̄ its rig spent.
PAPER_H_HI = PAPER_TABLE1[0.0][1]
PAPER_THRESHOLD_ROWS = {
    alpha: (theta / PAPER_H_HI, h_bar / PAPER_H_HI, c_bar)
    for alpha, (theta, h_bar, c_bar, _, _) in PAPER_TABLE1.items()
    if alpha > 0
}


@dataclass
class RigRun:
    """A fresh simulated rig from rest, driven by the product's control loop (`sim_session`):
    the rendered camera, the vision, the servo clamping and the loop's revolution bookkeeping.
    H̄ is what the product measures (NaN for a revolution the vision could not measure)."""

    session: SimSession

    @classmethod
    def start(cls, params: SimParams, seed: int, config: RigConfig | None = None) -> RigRun:
        return cls(sim_session(seed=seed, config=config, params=params))

    def revolution(self, action: str) -> float:
        return float(self.plan([action])[0])

    def plan(self, actions: list[str]) -> np.ndarray:
        return h_bars(self.session.run(ScheduleProgram(actions, label="plan")))

    def policy(self, policy: Policy, revolutions: int) -> tuple[np.ndarray, np.ndarray]:
        """H̄ and cost of each revolution under a policy, deciding from the last H̄."""
        program = PolicyProgram(policy, revolutions, label="policy", mode=Mode.EVALUATION)
        done = self.session.run(program)
        return h_bars(done), np.array([r.cost for r in done])


def h_bars(revolutions: list[RevolutionEvent]) -> np.ndarray:
    return np.array([r.features.h_bar if r.features.valid else np.nan for r in revolutions])


def climb_and_decay(params: SimParams, seed: int) -> tuple[float, np.ndarray, np.ndarray]:
    """H_rest (one hold from rest), H̄ of 40 a1 revolutions, then of 30 a0 revolutions."""
    run = RigRun.start(params, seed)
    h_rest = run.revolution("a0")
    climb = run.plan(["a1"] * CLIMB_REVOLUTIONS)
    decay = run.plan(["a0"] * DECAY_REVOLUTIONS)
    return h_rest, climb, decay


def probing_transitions(params: SimParams, seed: int) -> list[tuple[float, str, float]]:
    """(H̄ before, action, H̄ after) under the paper's a1^k a0^k a1^k a0^10, k = 1..10."""
    run = RigRun.start(params, seed)
    actions = probing_run(range(1, 11))
    h = run.plan(["a0", *actions])
    return [
        (before, action, after)
        for before, action, after in zip(h[:-1], actions, h[1:], strict=True)
        if np.isfinite(before) and np.isfinite(after)
    ]


def threshold_policy(
    params: SimParams, seed: int, threshold_px: float, revolutions: int
) -> tuple[float, float]:
    """Mean H̄ and mean cost of 'a1 below θ, a0 above', deciding from the last H̄."""
    run = RigRun.start(params, seed)
    run.revolution("a0")
    h, costs = run.policy(ThresholdPolicy(threshold_px), revolutions)
    valid = np.isfinite(h)
    return float(np.mean(h[valid])), float(np.mean(costs[valid]))


def mean_over_seeds(params: SimParams, seeds: int, threshold_px: float) -> tuple[float, float]:
    """Mean H̄ and cost of a threshold policy over rig seeds 0…seeds−1."""
    results = [threshold_policy(params, s, threshold_px, POLICY_REVOLUTIONS) for s in range(seeds)]
    h_bar, cost = np.mean(results, axis=0)
    return float(h_bar), float(cost)


def recovery(params: SimParams, seed: int, coast_revolutions: int) -> tuple[float, int | None]:
    """H̄ after coasting k revolutions from the high orbit, and the a1 revolutions to regain it."""
    run = RigRun.start(params, seed)
    run.plan(["a0"] + ["a1"] * CLIMB_REVOLUTIONS)
    h_hi = np.nanmean(run.plan(["a1"] * 8))
    low = run.plan(["a0"] * coast_revolutions)[-1]
    return float(low), first_reaching(run.plan(["a1"] * 30), 0.9 * h_hi)


def advance_cost_ms(params: SimParams, revolutions: int = 50) -> float:
    """CPU milliseconds per 0.72 s of simulated time, as the loop drives it under a1."""
    world = SimWorld(params, seed=0)
    schedule = Ellipse().schedule((NEUTRAL_NOTCH, NEUTRAL_NOTCH))
    started = time.process_time()
    for _ in range(revolutions):
        for targets in schedule:
            world.set_targets(targets)
            world.advance(LOOP_PERIOD_S)
    return (time.process_time() - started) / revolutions * 1000


def first_reaching(h_bars: np.ndarray, level: float) -> int | None:
    """1-based revolution at which H̄ first reaches `level`, or None."""
    hits = np.flatnonzero(h_bars >= level)
    return int(hits[0]) + 1 if hits.size else None


def first_below(h_bars: np.ndarray, level: float) -> int | None:
    hits = np.flatnonzero(h_bars < level)
    return int(hits[0]) + 1 if hits.size else None


def spread_ratio(
    transitions: list[tuple[float, str, float]], low_px: float, high_px: float
) -> dict:
    """Residual spread of the next H̄ after a1 and after a0 from starting heights in a band.

    The mean next H̄ is a smooth function of the start; the spread is the std of the residual
    from a quadratic fit per action, so a consistent trend does not count as uncertainty.
    """
    out = {}
    for name in ("a0", "a1"):
        pairs = np.array(
            [(h, n) for h, a, n in transitions if a == name and low_px <= h <= high_px]
        )
        if len(pairs) < 5:
            out[name] = (len(pairs), float("nan"))
            continue
        coeffs = np.polyfit(pairs[:, 0], pairs[:, 1], 2)
        residual = pairs[:, 1] - np.polyval(coeffs, pairs[:, 0])
        out[name] = (len(pairs), float(np.std(residual)))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--policy-seeds", type=int, default=10)
    parser.add_argument(
        "--set", nargs="*", default=[], metavar="NAME=VALUE", help="override SimParams fields"
    )
    args = parser.parse_args()
    overrides = dict(item.split("=", 1) for item in args.set)
    params = dataclasses.replace(
        SimParams(), **{k: ast.literal_eval(v) for k, v in overrides.items()}
    )
    seeds = range(args.seeds)
    print(params)

    print(f"advance(0.72) costs {advance_cost_ms(params):.2f} ms of CPU")
    started = time.process_time()
    runs = [climb_and_decay(params, s) for s in seeds]
    h_rest = float(np.nanmean([r[0] for r in runs]))
    h_hi_seed = np.array([np.nanmean(r[1][HIGH_REVOLUTIONS]) for r in runs])
    h_hi = float(h_hi_seed.mean())
    firsts = [first_reaching(r[1], 0.9 * hi) for r, hi in zip(runs, h_hi_seed, strict=True)]
    within = []
    for r, hi, first in zip(runs, h_hi_seed, firsts, strict=True):
        after = r[1][(first or CLIMB_REVOLUTIONS) :]
        within.extend(np.abs(after - hi) <= 0.15 * hi)
    ok_first = sum(f is not None and 3 <= f <= 6 for f in firsts) / len(firsts)
    print(f"\nH_rest = {h_rest:.2f} px, H_hi = {h_hi:.2f} px (per-seed std {h_hi_seed.std():.2f})")
    print(f"1. first revolution reaching 0.9·H_hi: {firsts}")
    print(f"   in 3..6: {ok_first:.0%} of seeds (need ≥ 90 %)")
    print(f"   revolutions within ±15 % of H_hi afterwards: {np.mean(within):.1%} (need ≥ 95 %)")

    weak_max = [
        np.nanmax(RigRun.start(params, s, WEAK_A1).plan(["a0"] + ["a1"] * WEAK_REVOLUTIONS))
        for s in seeds
    ]
    print(
        f"2. weak ellipse, max H̄ over {WEAK_REVOLUTIONS} revolutions: "
        f"{max(weak_max):.2f} px = {max(weak_max) / h_hi:.2f}·H_hi (need < 0.70)"
    )

    level = h_rest + 0.2 * (h_hi - h_rest)
    drops = [first_below(r[2], level) for r in runs]
    print(f"3. a0 revolutions until H̄ < H_rest + 0.2·(H_hi − H_rest) = {level:.1f} px: {drops}")
    print(f"   in 6..14: {sum(d is not None and 6 <= d <= 14 for d in drops) / len(drops):.0%}")

    transitions = [t for s in seeds for t in probing_transitions(params, s)]
    spread = spread_ratio(transitions, 0.3 * h_hi, 0.85 * h_hi)
    ratio = spread["a1"][1] / spread["a0"][1]
    print(
        f"4. probing, next-H̄ residual std from {0.3 * h_hi:.0f}–{0.85 * h_hi:.0f} px: "
        f"a1 {spread['a1'][1]:.2f} px (n={spread['a1'][0]}), "
        f"a0 {spread['a0'][1]:.2f} px (n={spread['a0'][0]}), ratio {ratio:.1f}"
    )

    print(
        f"5. threshold policies over {args.policy_seeds} seeds × {POLICY_REVOLUTIONS} revolutions"
    )
    print("   θ/H_hi   H̄      C̄     R(α=1)  R(α=2)")
    for fraction in (np.inf, 0.98, 0.96, 0.94, 0.92, 0.9, 0.85, 0.8, 0.7):
        h_bar, cost = mean_over_seeds(params, args.policy_seeds, fraction * h_hi)
        print(
            f"   {fraction:6.2f}  {h_bar:6.2f}  {cost:5.2f}  {h_bar - cost:6.2f}  "
            f"{h_bar - 2 * cost:6.2f}"
        )
    print("6. the paper's thresholds, as fractions of its H_hi, against what its rig measured")
    for alpha, (fraction, paper_h, paper_c) in PAPER_THRESHOLD_ROWS.items():
        h_bar, cost = mean_over_seeds(params, args.policy_seeds, fraction * h_hi)
        print(
            f"   α = {alpha:g}: θ = {fraction:.3f}·H_hi: H̄ {h_bar / h_hi:.3f}·H_hi, C̄ {cost:.2f} "
            f"(paper {paper_h:.3f}·H_hi, {paper_c:.2f})"
        )
    print("   a1 revolutions to regain 0.9·H_hi after coasting k revolutions (from rest: see 1.)")
    for k in (2, 4, 6, 8):
        results = [recovery(params, s, k) for s in range(args.policy_seeds)]
        low_px = np.mean([r[0] for r in results])
        print(f"   k={k}, from H̄ {low_px:5.1f} px: {[r[1] for r in results]}")
    print(f"\nCPU time {time.process_time() - started:.0f} s")


if __name__ == "__main__":
    main()

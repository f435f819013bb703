"""Measure the simulated rig against the behaviour the paper reports (section 3), over seeds.

Every run goes through the product's control loop on a fresh rig (`app.rig.simulate`), so H̄ is
measured as the product measures it: rendered camera, vision, revolution bookkeeping.

Run: .venv/bin/python benchmarks/calibrate_sim.py [--seeds 20] [--policy-seeds 10]
A variant rig, calibrated on criteria 1–5 and Table 1's α = 1 row only (the α = 2 row held out):
     .venv/bin/python benchmarks/calibrate_sim.py --hold-out \\
         --rig docs/calibration/rigs/NAME.toml [--set cord_compliance_m_per_n=0.02 …] \\
         [--record docs/calibration/calibration_tries.json --label L]
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import json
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
from app.rig.config import LOOP_PERIOD_S, RigConfig, SimSection, load_rig_config
from app.rig.simulate import SimSession, sim_session
from hardware.interfaces import NEUTRAL_NOTCH
from hardware.sim.params import SimParams
from hardware.sim.world import SimWorld

WEAK_AMPLITUDES_NOTCHES = (10, 15)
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


def climb_and_decay(
    params: SimParams, seed: int, config: RigConfig | None = None
) -> tuple[float, np.ndarray, np.ndarray]:
    """H_rest (one hold from rest), H̄ of 40 a1 revolutions, then of 30 a0 revolutions."""
    run = RigRun.start(params, seed, config)
    h_rest = run.revolution("a0")
    climb = run.plan(["a1"] * CLIMB_REVOLUTIONS)
    decay = run.plan(["a0"] * DECAY_REVOLUTIONS)
    return h_rest, climb, decay


def probing_transitions(
    params: SimParams, seed: int, config: RigConfig | None = None
) -> list[tuple[float, str, float]]:
    """(H̄ before, action, H̄ after) under the paper's a1^k a0^k a1^k a0^10, k = 1..10."""
    run = RigRun.start(params, seed, config)
    actions = probing_run(range(1, 11))
    h = run.plan(["a0", *actions])
    return [
        (before, action, after)
        for before, action, after in zip(h[:-1], actions, h[1:], strict=True)
        if np.isfinite(before) and np.isfinite(after)
    ]


def threshold_policy(
    params: SimParams,
    seed: int,
    threshold_px: float,
    revolutions: int,
    config: RigConfig | None = None,
) -> tuple[float, float]:
    """Mean H̄ and mean cost of 'a1 below θ, a0 above', deciding from the last H̄."""
    run = RigRun.start(params, seed, config)
    run.revolution("a0")
    h, costs = run.policy(ThresholdPolicy(threshold_px), revolutions)
    valid = np.isfinite(h)
    return float(np.mean(h[valid])), float(np.mean(costs[valid]))


def mean_over_seeds(
    params: SimParams, seeds: int, threshold_px: float, config: RigConfig | None = None
) -> tuple[float, float]:
    """Mean H̄ and cost of a threshold policy over rig seeds 0…seeds−1."""
    results = [
        threshold_policy(params, s, threshold_px, POLICY_REVOLUTIONS, config) for s in range(seeds)
    ]
    h_bar, cost = np.mean(results, axis=0)
    return float(h_bar), float(cost)


def recovery(
    params: SimParams, seed: int, coast_revolutions: int, config: RigConfig | None = None
) -> tuple[float, int | None]:
    """H̄ after coasting k revolutions from the high orbit, and the a1 revolutions to regain it."""
    run = RigRun.start(params, seed, config)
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


PAPER_ALPHA1_H_FRACTION, PAPER_ALPHA1_C_BAR = PAPER_THRESHOLD_ROWS[1.0][1:]
CRITERION_5_FRACTION = 0.96


def rig_of(rig_file: Path | None, overrides: dict[str, str]) -> tuple[RigConfig, SimParams]:
    """The rig file's config (default the calibrated rig) with `--set` overrides: keys of its
    [sim] section are set there, validated as in a rig file; other SimParams fields directly."""
    config = load_rig_config(rig_file) if rig_file else RigConfig()
    values = {k: ast.literal_eval(v) for k, v in overrides.items()}
    in_file = {k: v for k, v in values.items() if k in SimSection.model_fields}
    config = config.replace("sim", **in_file) if in_file else config
    others = {k: v for k, v in values.items() if k not in in_file}
    return config, dataclasses.replace(config.sim.params(), **others)


def measure(
    config: RigConfig, params: SimParams, seeds: range, policy_seeds: int, hold_out: bool
) -> dict:
    """Criteria 1–6 as docs/calibration.md defines them, printed as they are measured; with
    `hold_out` only 1–5 and Table 1's α = 1 row (the α = 2 row and the threshold sweep, which
    would show the α = 2 trade-off, are left out)."""
    out: dict = {}
    runs = [climb_and_decay(params, s, config) for s in seeds]
    h_rest = float(np.nanmean([r[0] for r in runs]))
    h_hi_seed = np.array([np.nanmean(r[1][HIGH_REVOLUTIONS]) for r in runs])
    h_hi = float(h_hi_seed.mean())
    firsts = [first_reaching(r[1], 0.9 * hi) for r, hi in zip(runs, h_hi_seed, strict=True)]
    within = []
    for r, hi, first in zip(runs, h_hi_seed, firsts, strict=True):
        after = r[1][(first or CLIMB_REVOLUTIONS) :]
        within.extend(np.abs(after - hi) <= 0.15 * hi)
    ok_first = sum(f is not None and 3 <= f <= 6 for f in firsts) / len(firsts)
    out |= {"h_rest_px": h_rest, "h_hi_px": h_hi, "h_hi_seed_std_px": float(h_hi_seed.std())}
    out |= {"first_09": firsts, "first_09_in_3_6": ok_first, "within_15": float(np.mean(within))}
    print(f"\nH_rest = {h_rest:.2f} px, H_hi = {h_hi:.2f} px (per-seed std {h_hi_seed.std():.2f})")
    print(f"1. first revolution reaching 0.9·H_hi: {firsts}")
    print(f"   in 3..6: {ok_first:.0%} of seeds (need ≥ 90 %)")
    print(f"   revolutions within ±15 % of H_hi afterwards: {np.mean(within):.1%} (need ≥ 95 %)")

    weak = config.replace("actions", a1_amplitudes_notches=WEAK_AMPLITUDES_NOTCHES)
    weak_max = [
        np.nanmax(RigRun.start(params, s, weak).plan(["a0"] + ["a1"] * WEAK_REVOLUTIONS))
        for s in seeds
    ]
    out["weak_max_fraction"] = float(max(weak_max) / h_hi)
    print(
        f"2. weak ellipse, max H̄ over {WEAK_REVOLUTIONS} revolutions: "
        f"{max(weak_max):.2f} px = {max(weak_max) / h_hi:.2f}·H_hi (need < 0.70)"
    )

    level = h_rest + 0.2 * (h_hi - h_rest)
    drops = [first_below(r[2], level) for r in runs]
    out["decay"] = drops
    print(f"3. a0 revolutions until H̄ < H_rest + 0.2·(H_hi − H_rest) = {level:.1f} px: {drops}")
    print(f"   in 6..14: {sum(d is not None and 6 <= d <= 14 for d in drops) / len(drops):.0%}")

    transitions = [t for s in seeds for t in probing_transitions(params, s, config)]
    spread = spread_ratio(transitions, 0.3 * h_hi, 0.85 * h_hi)
    ratio = spread["a1"][1] / spread["a0"][1]
    out |= {"spread_a1_px": spread["a1"][1], "spread_a0_px": spread["a0"][1]}
    out["spread_ratio"] = ratio
    print(
        f"4. probing, next-H̄ residual std from {0.3 * h_hi:.0f}–{0.85 * h_hi:.0f} px: "
        f"a1 {spread['a1'][1]:.2f} px (n={spread['a1'][0]}), "
        f"a0 {spread['a0'][1]:.2f} px (n={spread['a0'][0]}), ratio {ratio:.1f}"
    )

    def policy(fraction: float) -> tuple[float, float]:
        return mean_over_seeds(params, policy_seeds, fraction * h_hi, config)

    print(f"5. threshold policies over {policy_seeds} seeds × {POLICY_REVOLUTIONS} revolutions")
    print("   θ/H_hi   H̄      C̄     R(α=1)  R(α=2)")
    fractions = (np.inf, 0.98, 0.96, 0.94, 0.92, 0.9, 0.85, 0.8, 0.7)
    table = {}
    for fraction in (np.inf, CRITERION_5_FRACTION) if hold_out else fractions:
        table[fraction] = h_bar, cost = policy(fraction)
        print(
            f"   {fraction:6.2f}  {h_bar:6.2f}  {cost:5.2f}  {h_bar - cost:6.2f}  "
            f"{h_bar - 2 * cost:6.2f}"
        )
    (h_always, c_always), (h_five, c_five) = table[np.inf], table[CRITERION_5_FRACTION]
    gains = [(h_five - a * c_five) - (h_always - a * c_always) for a in (1, 2)]
    out |= {"gain_alpha1": gains[0], "gain_alpha2": gains[1], "c_always": c_always}
    print("6. the paper's thresholds, as fractions of its H_hi, against what its rig measured")
    for alpha, (fraction, paper_h, paper_c) in PAPER_THRESHOLD_ROWS.items():
        if hold_out and alpha != 1.0:
            print(f"   α = {alpha:g}: held out")
            continue
        h_bar, cost = policy(fraction)
        out[f"alpha{alpha:g}_row_h_fraction"], out[f"alpha{alpha:g}_row_c_bar"] = h_bar / h_hi, cost
        print(
            f"   α = {alpha:g}: θ = {fraction:.3f}·H_hi: H̄ {h_bar / h_hi:.3f}·H_hi, C̄ {cost:.2f} "
            f"(paper {paper_h:.3f}·H_hi, {paper_c:.2f})"
        )
    if not hold_out:
        print("   a1 revolutions to regain 0.9·H_hi after coasting k revolutions (from rest: 1.)")
        for k in (2, 4, 6, 8):
            results = [recovery(params, s, k, config) for s in range(policy_seeds)]
            low_px = np.mean([r[0] for r in results])
            print(f"   k={k}, from H̄ {low_px:5.1f} px: {[r[1] for r in results]}")
    return out


def verdicts(m: dict) -> dict[str, bool]:
    """Each criterion met or not, at the bounds docs/calibration.md and the slow tests hold."""
    return {
        "1": 0.85 * 28 <= m["h_hi_px"] <= 1.15 * 28
        and m["first_09_in_3_6"] >= 0.9
        and m["within_15"] >= 0.95,
        "2": m["weak_max_fraction"] < 0.7,
        "3": all(d is not None and 6 <= d <= 14 for d in m["decay"]),
        "4": m["spread_ratio"] > 1.5,
        "5": m["c_always"] == 5.0 and m["gain_alpha1"] >= 0.5 and m["gain_alpha2"] >= 2.0,
        "alpha1_row": abs(m["alpha1_row_c_bar"] / PAPER_ALPHA1_C_BAR - 1) <= 0.05
        and abs(m["alpha1_row_h_fraction"] / PAPER_ALPHA1_H_FRACTION - 1) <= 0.05,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--policy-seeds", type=int, default=10)
    parser.add_argument("--rig", type=Path, help="a simulated rig file (a variant rig)")
    parser.add_argument(
        "--set",
        nargs="*",
        default=[],
        metavar="NAME=VALUE",
        help="override [sim] keys of the rig file, or other SimParams fields",
    )
    parser.add_argument(
        "--hold-out",
        action="store_true",
        help="criteria 1–5 and Table 1's α = 1 row only: calibrating a variant",
    )
    parser.add_argument("--record", type=Path, help="append the try to this JSON file")
    parser.add_argument("--label", help="the try's name in --record")
    args = parser.parse_args()
    overrides = dict(item.split("=", 1) for item in args.set)
    config, params = rig_of(args.rig, overrides)
    print(params)
    print(f"advance(0.72) costs {advance_cost_ms(params):.2f} ms of CPU")
    started = time.process_time()
    measured = measure(config, params, range(args.seeds), args.policy_seeds, args.hold_out)
    cpu_s = time.process_time() - started
    print(f"\nCPU time {cpu_s:.0f} s")
    if args.hold_out:
        met = verdicts(measured)
        print("criteria met: " + ", ".join(f"{k} {'yes' if v else 'NO'}" for k, v in met.items()))
    if args.record:
        record_try(args, config, measured, cpu_s)


def record_try(args: argparse.Namespace, config: RigConfig, measured: dict, cpu_s: float) -> None:
    """Append this calibration try (what was set, what was measured, its CPU cost) to a file."""
    tries = json.loads(args.record.read_text()) if args.record.exists() else []
    changed = config.sim.model_dump(exclude_defaults=True)
    changed.pop("seed", None)
    tries.append(
        {
            "label": args.label or (args.rig.stem if args.rig else "default"),
            "rig": str(args.rig) if args.rig else None,
            "sim": changed,
            "set": args.set,
            "seeds": args.seeds,
            "policy_seeds": args.policy_seeds,
            "hold_out": args.hold_out,
            "criteria": measured,
            "met": verdicts(measured) if args.hold_out else None,
            "cpu_s": round(cpu_s, 1),
        }
    )
    args.record.write_text(json.dumps(tries, indent=1) + "\n")


if __name__ == "__main__":
    main()

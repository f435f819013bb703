"""Measure the simulated rig against the behaviour the paper reports (section 3), over seeds.

Every run goes through the product's control loop on a fresh rig (`app.rig.simulate`), so H̄ is
measured as the product measures it: rendered camera, vision, revolution bookkeeping.

Run: .venv/bin/python benchmarks/calibrate_sim.py [--seeds 20] [--policy-seeds 10]
         [--rig FILE] [--set NAME=VALUE ...] [--criteria 1,2,…] [--out docs/calibration/rig.json]

docs/calibration.md's numbers are generated from the JSON of `--out` (`make docs`): the default
rig's in docs/calibration/rig.json, every variant tried in docs/calibration/variants/.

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
import math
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
THRESHOLD_FRACTIONS = (math.inf, 0.98, 0.96, 0.94, 0.92, 0.9, 0.85, 0.8, 0.7)
RECOVERY_COASTS = (1, 2, 4, 6, 8)
# Open-loop patterns (repeated), each after 20 revolutions of a1; revolutions 100–600 are kept.
ORBIT_PATTERNS = (
    ("a1",),
    ("a1", "a1", "a0"),
    ("a1", "a0"),
    ("a1", "a1", "a0", "a0"),
    ("a1", "a0", "a1", "a0", "a0"),
    ("a1", "a0", "a0"),
)
PATTERN_REVOLUTIONS = 600
PATTERN_KEPT = slice(100, 600)
PATTERN_SEEDS = 2
CRITERIA = ("1", "2", "3", "4", "5", "6", "recovery", "patterns")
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


def open_loop_patterns(
    params: SimParams, seeds: int, config: RigConfig | None = None
) -> list[dict]:
    """H̄ and C̄ of each repeated action pattern played open loop after 20 revolutions of a1,
    over revolutions 100–600 of one run per seed: which orbits the rig can hold at all."""
    rows = []
    for pattern in ORBIT_PATTERNS:
        per_seed = []
        for seed in range(seeds):
            run = RigRun.start(params, seed, config)
            run.revolution("a0")
            repeated = list(pattern) * PATTERN_REVOLUTIONS
            actions = ["a1"] * 20 + repeated[: PATTERN_REVOLUTIONS - 20]
            done = run.session.run(ScheduleProgram(actions, label="pattern", mode=Mode.EVALUATION))
            h = h_bars(done)[PATTERN_KEPT]
            cost = np.array([r.cost for r in done])[PATTERN_KEPT]
            per_seed.append((np.nanmean(h), np.mean(cost[np.isfinite(h)])))
        h_bar, c_bar = np.mean(per_seed, axis=0)
        rows.append({"pattern": " ".join(pattern), "h_bar": float(h_bar), "c_bar": float(c_bar)})
    return rows


def _mean(values) -> float:
    return float(np.mean(values))


def calibrate(
    params: SimParams,
    seeds: int,
    policy_seeds: int,
    criteria: set[str],
    fractions: tuple[float, ...] = THRESHOLD_FRACTIONS,
    config: RigConfig | None = None,
    alphas: tuple[float, ...] = tuple(PAPER_THRESHOLD_ROWS),
) -> dict:
    """Every criterion asked for, as a JSON-ready dict (docs/calibration.md is written from it),
    on the rig `config` (default the calibrated one); criterion 5 sweeps θ over `fractions` of
    H_hi, criterion 6 runs Table 1's rows of `alphas`."""
    config = config or RigConfig()
    started = time.process_time()
    result: dict = {"seeds": seeds, "policy_seeds": policy_seeds}
    runs = [climb_and_decay(params, s, config) for s in range(seeds)]
    h_rest = float(np.nanmean([r[0] for r in runs]))
    h_hi_seed = np.array([np.nanmean(r[1][HIGH_REVOLUTIONS]) for r in runs])
    h_hi = float(h_hi_seed.mean())
    result |= {"h_rest_px": h_rest, "h_hi_px": h_hi, "h_hi_seed_std_px": float(h_hi_seed.std())}
    if "1" in criteria:
        firsts = [first_reaching(r[1], 0.9 * hi) for r, hi in zip(runs, h_hi_seed, strict=True)]
        within = []
        for r, hi, first in zip(runs, h_hi_seed, firsts, strict=True):
            after = r[1][(first or CLIMB_REVOLUTIONS) :]
            within.extend(np.abs(after - hi) <= 0.15 * hi)
        result["climb"] = {"first_at_0.9_h_hi": firsts, "within_15_percent": float(np.mean(within))}
    if "2" in criteria:
        weak_rig = config.replace("actions", a1_amplitudes_notches=WEAK_AMPLITUDES_NOTCHES)
        weak = [
            np.nanmax(RigRun.start(params, s, weak_rig).plan(["a0"] + ["a1"] * WEAK_REVOLUTIONS))
            for s in range(seeds)
        ]
        result["weak_max_px"] = float(max(weak))
    if "3" in criteria:
        level = h_rest + 0.2 * (h_hi - h_rest)
        result["decay"] = {
            "level_px": level,
            "revolutions": [first_below(r[2], level) for r in runs],
        }
    if "4" in criteria:
        transitions = [t for s in range(seeds) for t in probing_transitions(params, s, config)]
        spread = spread_ratio(transitions, 0.3 * h_hi, 0.85 * h_hi)
        result["spread"] = {
            "band_px": [0.3 * h_hi, 0.85 * h_hi],
            **{a: {"n": n, "residual_std_px": std} for a, (n, std) in spread.items()},
        }
    if "5" in criteria:
        result["thresholds"] = [
            {
                "fraction": fraction,
                **dict(
                    zip(
                        ("h_bar", "c_bar"),
                        mean_over_seeds(params, policy_seeds, fraction * h_hi, config),
                        strict=True,
                    )
                ),
            }
            for fraction in fractions
        ]
    if "6" in criteria:
        result["paper_thresholds"] = []
        for alpha in alphas:
            fraction, paper_h, paper_c = PAPER_THRESHOLD_ROWS[alpha]
            h_bar, cost = mean_over_seeds(params, policy_seeds, fraction * h_hi, config)
            result["paper_thresholds"].append(
                {
                    "alpha": alpha,
                    "fraction": fraction,
                    "h_bar": h_bar,
                    "c_bar": cost,
                    "paper_h_bar_fraction": paper_h,
                    "paper_c_bar": paper_c,
                }
            )
    if "recovery" in criteria:
        result["recovery"] = []
        for k in RECOVERY_COASTS:
            found = [recovery(params, s, k, config) for s in range(policy_seeds)]
            result["recovery"].append(
                {"coast": k, "low_px": _mean([f[0] for f in found]), "a1": [f[1] for f in found]}
            )
    if "patterns" in criteria:
        result["patterns"] = open_loop_patterns(params, PATTERN_SEEDS, config)
    result["cpu_s"] = time.process_time() - started
    return result


def report(result: dict) -> None:
    """What `calibrate` measured, as lines to read."""
    h_hi = result["h_hi_px"]
    print(f"H_rest = {result['h_rest_px']:.2f} px, H_hi = {h_hi:.2f} px")
    for key in ("climb", "weak_max_px", "decay", "spread"):
        if key in result:
            print(f"{key}: {result[key]}")
    for row in result.get("thresholds", ()):
        h_bar, c_bar = row["h_bar"], row["c_bar"]
        print(
            f"θ = {row['fraction']:g}·H_hi: H̄ {h_bar:.2f}, C̄ {c_bar:.2f}, R(α=1) "
            f"{h_bar - c_bar:.2f}, R(α=2) {h_bar - 2 * c_bar:.2f}"
        )
    for row in result.get("paper_thresholds", ()):
        print(
            f"paper's θ at α = {row['alpha']:g}: H̄ {row['h_bar'] / h_hi:.3f}·H_hi, "
            f"C̄ {row['c_bar']:.2f} (paper {row['paper_h_bar_fraction']:.3f}·H_hi, "
            f"{row['paper_c_bar']:.2f})"
        )
    for row in result.get("recovery", ()):
        print(f"after {row['coast']} of coasting (H̄ {row['low_px']:.1f} px): a1 {row['a1']}")
    for row in result.get("patterns", ()):
        print(f"open loop {row['pattern']}: H̄ {row['h_bar']:.2f}, C̄ {row['c_bar']:.2f}")
    print(f"CPU time {result['cpu_s']:.0f} s")


# A variant's calibration: criteria 1–5 and Table 1's α = 1 row, the α = 2 row held out (and the
# threshold sweep beyond criterion 5's θ, which would show the α = 2 trade-off).
CRITERION_5_FRACTION = 0.96
HOLD_OUT_CRITERIA = {"1", "2", "3", "4", "5", "6"}
HOLD_OUT_FRACTIONS = (math.inf, CRITERION_5_FRACTION)
PAPER_ALPHA1_H_FRACTION, PAPER_ALPHA1_C_BAR = PAPER_THRESHOLD_ROWS[1.0][1:]


def held_out_measures(result: dict) -> dict:
    """What `verdicts` judges, from a held-out `calibrate` result (the records' flat keys)."""
    firsts = result["climb"]["first_at_0.9_h_hi"]
    spread = {a: result["spread"][a]["residual_std_px"] for a in ("a1", "a0")}
    policy = {row["fraction"]: (row["h_bar"], row["c_bar"]) for row in result["thresholds"]}
    (h_always, c_always), (h_five, c_five) = policy[math.inf], policy[CRITERION_5_FRACTION]
    gains = [(h_five - a * c_five) - (h_always - a * c_always) for a in (1, 2)]
    (row,) = (r for r in result["paper_thresholds"] if r["alpha"] == 1.0)
    return {
        **{k: result[k] for k in ("h_rest_px", "h_hi_px", "h_hi_seed_std_px")},
        "first_09": firsts,
        "first_09_in_3_6": sum(f is not None and 3 <= f <= 6 for f in firsts) / len(firsts),
        "within_15": result["climb"]["within_15_percent"],
        "weak_max_fraction": result["weak_max_px"] / result["h_hi_px"],
        "decay": result["decay"]["revolutions"],
        "spread_a1_px": spread["a1"],
        "spread_a0_px": spread["a0"],
        "spread_ratio": spread["a1"] / spread["a0"],
        "gain_alpha1": gains[0],
        "gain_alpha2": gains[1],
        "c_always": c_always,
        "alpha1_row_h_fraction": row["h_bar"] / result["h_hi_px"],
        "alpha1_row_c_bar": row["c_bar"],
    }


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


def rig_of(rig_file: Path | None, overrides: dict[str, str]) -> tuple[RigConfig, SimParams]:
    """The rig file's config (default the calibrated rig) with `--set` overrides: keys of its
    [sim] section are set there, validated as in a rig file; other SimParams fields directly."""
    config = load_rig_config(rig_file) if rig_file else RigConfig()
    values = {k: ast.literal_eval(v) for k, v in overrides.items()}
    in_file = {k: v for k, v in values.items() if k in SimSection.model_fields}
    config = config.replace("sim", **in_file) if in_file else config
    others = {k: v for k, v in values.items() if k not in in_file}
    return config, dataclasses.replace(config.sim.params(), **others)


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
        "--criteria",
        default=",".join(CRITERIA),
        help=f"which to measure, of {','.join(CRITERIA)} (H_rest and H_hi always)",
    )
    parser.add_argument(
        "--thresholds",
        default=",".join(f"{f:g}" for f in THRESHOLD_FRACTIONS),
        help="criterion 5's θ as fractions of H_hi (inf: always a1)",
    )
    parser.add_argument(
        "--hold-out",
        action="store_true",
        help="criteria 1–5 and Table 1's α = 1 row only: calibrating a variant",
    )
    parser.add_argument("--out", type=Path, help="write the results as JSON here")
    parser.add_argument("--record", type=Path, help="append the held-out try to this JSON file")
    parser.add_argument("--label", help="the try's name in --record")
    args = parser.parse_args()
    if args.record and not args.hold_out:
        parser.error("--record: a try is recorded with --hold-out")
    overrides = dict(item.split("=", 1) for item in args.set)
    config, params = rig_of(args.rig, overrides)
    criteria = set(args.criteria.split(","))
    if not criteria <= set(CRITERIA):
        parser.error(f"--criteria: unknown {sorted(criteria - set(CRITERIA))}")
    fractions = tuple(float(f) for f in args.thresholds.split(","))
    alphas = tuple(PAPER_THRESHOLD_ROWS)
    if args.hold_out:
        criteria, fractions, alphas = HOLD_OUT_CRITERIA, HOLD_OUT_FRACTIONS, (1.0,)
    print(params)
    print(f"advance(0.72) costs {advance_cost_ms(params):.2f} ms of CPU")
    result = calibrate(params, args.seeds, args.policy_seeds, criteria, fractions, config, alphas)
    report(result)
    if args.hold_out:
        met = verdicts(held_out_measures(result))
        print("criteria met: " + ", ".join(f"{k} {'yes' if v else 'NO'}" for k, v in met.items()))
    if args.out is not None:
        document = {"overrides": overrides, "params": dataclasses.asdict(params)} | result
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(document, indent=2) + "\n")
        print(f"wrote {args.out}")
    if args.record:
        measured = held_out_measures(result)
        fields = {"set": args.set, "seeds": args.seeds, "policy_seeds": args.policy_seeds}
        fields |= {"hold_out": True, "criteria": measured, "met": verdicts(measured)}
        append_try(args, config, fields | {"cpu_s": round(result["cpu_s"], 1)})


def append_try(args: argparse.Namespace, config: RigConfig, fields: dict) -> None:
    """Append a try to the record file `args.record`: its label, rig file and [sim] settings
    (what differs from the default rig), then `fields` (what it measured, its CPU cost)."""
    tries = json.loads(args.record.read_text()) if args.record.exists() else []
    changed = config.sim.model_dump(exclude_defaults=True)
    changed.pop("seed", None)
    tries.append(
        {
            "label": args.label or (args.rig.stem if args.rig else "default"),
            "rig": str(args.rig) if args.rig else None,
            "sim": changed,
            **fields,
        }
    )
    args.record.write_text(json.dumps(tries, indent=1) + "\n")


if __name__ == "__main__":
    main()

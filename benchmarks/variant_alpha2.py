"""The held-out check of a variant rig: does the learned α = 2 policy hold a lower, cheaper orbit?

For each seed, as `gyre reproduce` does on the rig: explore with the paper's probing schedule (two
runs, k = 1…10), fit the α = 1 and α = 2 models (k-means, N_s = 10, five fit seeds), and evaluate
both policies for 1000 revolutions from rest (common random numbers). H_hi is measured on the
same rig (revolutions 10–40 of a1 from rest, criterion 1). The variant passes (issue 22, goal 4)
if, over the seeds, the α = 2 policy's H̄ and C̄ are both below the α = 1 policy's (the paired
differences' 95 % intervals below zero) and its mean H̄ / H_hi and C̄ lie within 5 % of the paper's
0.886 and 2.28.

Run it only after the variant was calibrated on criteria 1–5 and Table 1's α = 1 row
(benchmarks/calibrate_sim.py --hold-out):

    .venv/bin/python benchmarks/variant_alpha2.py --rig docs/calibration/rigs/NAME.toml --seeds 5 \\
        [--set KEY=VALUE …] [--record docs/calibration/alpha2_tries.json --label L]
"""

from __future__ import annotations

import argparse
import ast
import json
import sys
import time
from pathlib import Path

import numpy as np
from calibrate_sim import append_try  # a sibling script: run as python benchmarks/variant_alpha2.py

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from app.control.programs import ScheduleProgram
from app.control.schedules import paper_schedule
from app.experiments.reproduce import PAPER_TABLE1
from app.experiments.runs import evaluate_many, explore, run_seed
from app.learning import fit_model
from app.learning.jsonable import to_json
from app.rig.config import RigConfig, load_rig_config
from app.rig.simulate import sim_session

ALPHAS = (1.0, 2.0)
N_STATES = 10
FIT_SEEDS = (0, 1, 2, 3, 4)
EVALUATION_REVOLUTIONS = 1000
H_HI_RUN = 200  # the rig seed of the climb that measures H_hi: 1000·seed + 200
PAPER_H_HI = PAPER_TABLE1[0.0][1]
PAPER_ALPHA2_H_FRACTION = PAPER_TABLE1[2.0][1] / PAPER_H_HI  # 0.886
PAPER_ALPHA2_C_BAR = PAPER_TABLE1[2.0][2]  # 2.28
TOLERANCE = 0.05


def high_orbit_px(config: RigConfig, seed: int) -> float:
    """H_hi: mean H̄ of revolutions 10–40 of a1 from rest."""
    session = sim_session(seed=run_seed(seed, H_HI_RUN), config=config)
    done = session.run(ScheduleProgram(["a1"] * 40))
    return float(np.nanmean([r.features.h_bar for r in done[9:] if r.features.valid]))


def one_seed(config: RigConfig, seed: int) -> dict:
    """Explore, fit α = 1 and 2, evaluate both policies; H̄, C̄ and θ of each, and H_hi."""
    transitions = explore(paper_schedule(2, 1, 10), seed=seed, config=config)
    models = {a: fit_model(transitions, a, N_STATES, seeds=FIT_SEEDS) for a in ALPHAS}
    policies = [models[a].policy() for a in ALPHAS]
    evaluations = evaluate_many(
        policies, EVALUATION_REVOLUTIONS, seed=seed, workers=1, config=config
    )
    row = {"seed": seed, "h_hi_px": high_orbit_px(config, seed)}
    for alpha, model, evaluation in zip(ALPHAS, models.values(), evaluations, strict=True):
        summary = evaluation.summary(alpha)
        row[f"alpha{alpha:g}"] = {
            "theta": to_json(model.theta),
            "h_bar": summary.h_bar,
            "c_bar": summary.c_bar,
            "r_bar": summary.r_bar,
            "r_hat": model.r_hat,
        }
    return row


def mean_ci(values: list[float]) -> tuple[float, float]:
    """Mean and the half-width of its 95 % interval (t, n − 1 degrees of freedom)."""
    from scipy import stats

    a = np.asarray(values, dtype=float)
    if len(a) < 2:
        return float(a.mean()), float("nan")
    return float(a.mean()), float(stats.t.ppf(0.975, len(a) - 1) * a.std(ddof=1) / np.sqrt(len(a)))


def verdict(rows: list[dict]) -> dict:
    """The goal's test over the seeds, with paired differences α = 2 − α = 1."""
    h1 = [r["alpha1"]["h_bar"] for r in rows]
    h2 = [r["alpha2"]["h_bar"] for r in rows]
    c1 = [r["alpha1"]["c_bar"] for r in rows]
    c2 = [r["alpha2"]["c_bar"] for r in rows]
    fraction2 = [r["alpha2"]["h_bar"] / r["h_hi_px"] for r in rows]
    fraction1 = [r["alpha1"]["h_bar"] / r["h_hi_px"] for r in rows]
    dh = mean_ci(list(np.subtract(h2, h1)))
    dc = mean_ci(list(np.subtract(c2, c1)))
    f2, c2_mean = mean_ci(fraction2), mean_ci(c2)
    result = {
        "alpha1_h_fraction": mean_ci(fraction1),
        "alpha1_c_bar": mean_ci(c1),
        "alpha2_h_fraction": f2,
        "alpha2_c_bar": c2_mean,
        "h_bar_difference": dh,
        "c_bar_difference": dc,
        # Seeds where both α ran the same orbit (equal runs: common random numbers).
        "same_orbit_seeds": sum(
            a == b for a, b in zip(zip(h1, c1, strict=True), zip(h2, c2, strict=True), strict=True)
        ),
    }
    # Lower and cheaper over the seeds: both paired differences' 95 % intervals below zero.
    result["lower_and_cheaper"] = bool(dh[0] + dh[1] < 0 and dc[0] + dc[1] < 0)
    result["h_within_5pct"] = abs(f2[0] / PAPER_ALPHA2_H_FRACTION - 1) <= TOLERANCE
    result["c_within_5pct"] = abs(c2_mean[0] / PAPER_ALPHA2_C_BAR - 1) <= TOLERANCE
    result["passes"] = all(
        result[k] for k in ("lower_and_cheaper", "h_within_5pct", "c_within_5pct")
    )
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--rig", type=Path, help="a simulated rig file (default the calibrated)")
    parser.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="[sim] keys")
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--record", type=Path, help="append the result to this JSON file")
    parser.add_argument("--label", help="the try's name in --record")
    args = parser.parse_args()
    config = load_rig_config(args.rig) if args.rig else RigConfig()
    values = {k: ast.literal_eval(v) for k, v in (item.split("=", 1) for item in args.set)}
    if values:
        config = config.replace("sim", **values)
    started = time.process_time()
    rows = []
    for seed in range(args.seeds):
        rows.append(one_seed(config, seed))
        r = rows[-1]
        print(
            f"seed {seed}: H_hi {r['h_hi_px']:.2f}; "
            + "; ".join(
                f"α={a:g} θ {r[f'alpha{a:g}']['theta']} H̄ {r[f'alpha{a:g}']['h_bar']:.2f} "
                f"C̄ {r[f'alpha{a:g}']['c_bar']:.2f}"
                for a in ALPHAS
            ),
            flush=True,
        )
    cpu_s = time.process_time() - started
    result = verdict(rows)
    print(json.dumps(result, indent=1))
    print(f"CPU time {cpu_s:.0f} s")
    if args.record:
        fields = {"seeds": args.seeds, "result": result, "per_seed": rows}
        append_try(args, config, fields | {"cpu_s": round(cpu_s, 1)})


if __name__ == "__main__":
    main()

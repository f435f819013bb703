"""Rewrite docs/calibration.md's tables of variant-rig tries from their records.

The records are docs/calibration/calibration_tries.json (`calibrate_sim.py --hold-out --record`:
criteria 1–5 and Table 1's α = 1 row), docs/calibration/alpha2_tries.json
(`variant_alpha2.py --record`: the held-out α = 2 row) and one `gyre reproduce` results.json.
Each table sits between its BEGIN and END markers; nothing else in the file is touched. `--check`
exits 1 if the file is not what the records make.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from app.experiments.reproduce import table1_markdown
from app.learning.jsonable import from_json
from app.learning.threshold import format_theta

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "calibration.md"
RECORDS = ROOT / "docs" / "calibration"
CALIBRATION = RECORDS / "calibration_tries.json"
ALPHA2 = RECORDS / "alpha2_tries.json"
# `gyre reproduce --rig docs/calibration/rigs/rotor-sag.toml --seed 0`'s results.json, after the
# held-out check: the learned policies beside every fixed threshold (the oracle's sweep).
REPRODUCE = RECORDS / "reproduce_rotor-sag_seed0.json"
MARKERS = {
    "calibration": (
        "<!-- calibration tries: written by benchmarks/calibration_table.py from "
        "docs/calibration/calibration_tries.json -->",
        "<!-- end of calibration tries -->",
    ),
    "alpha2": (
        "<!-- alpha2 tries: written by benchmarks/calibration_table.py from "
        "docs/calibration/alpha2_tries.json -->",
        "<!-- end of alpha2 tries -->",
    ),
    "reproduce": (
        "<!-- reproduce on the pair: written by benchmarks/calibration_table.py from "
        "docs/calibration/reproduce_rotor-sag_seed0.json -->",
        "<!-- end of reproduce on the pair -->",
    ),
}


def _settings(sim: dict) -> str:
    """The [sim] keys a try set, as `key = value`."""
    if not sim:
        return "(calibrated rig)"
    return ", ".join(f"{k} = {_value(v)}" for k, v in sim.items())


def _value(v: object) -> str:
    if isinstance(v, list | tuple):
        return "(" + ", ".join(_value(x) for x in v) + ")"
    return f"{v:g}" if isinstance(v, float) else str(v)


def _yes(met: bool) -> str:
    return "yes" if met else "**no**"


def calibration_table(tries: list[dict]) -> str:
    lines = [
        "| try | [sim] set | seeds | H_hi | 1. climb to 0.9·H_hi | 2. weak | 3. a0 decay "
        "| 4. spread ratio | 5. gain α = 1, 2 | α = 1 row: H̄/H_hi, C̄ | met | CPU s |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for t in tries:
        c, met = t["criteria"], t["met"]
        firsts = [f for f in c["first_09"] if f is not None]
        climb = f"{min(firsts)}–{max(firsts)}" if firsts else "never"
        drops = [d for d in c["decay"] if d is not None]
        decay = f"{min(drops)}–{max(drops)}" if len(drops) == len(c["decay"]) else "some never"
        unmet = [k.replace("alpha1_row", "α = 1 row") for k, v in met.items() if not v]
        cells = [
            t["label"],
            _settings(t["sim"]),
            f"{t['seeds']} / {t['policy_seeds']}",
            f"{c['h_hi_px']:.2f}",
            f"{climb} ({c['first_09_in_3_6']:.0%} in 3–6, {c['within_15']:.0%} steady)",
            f"{c['weak_max_fraction']:.2f}",
            decay,
            f"{c['spread_ratio']:.1f}",
            f"{c['gain_alpha1']:+.2f}, {c['gain_alpha2']:+.2f}",
            f"{c['alpha1_row_h_fraction']:.3f}, {c['alpha1_row_c_bar']:.2f}",
            "all" if not unmet else "not " + ", ".join(unmet),
            f"{t['cpu_s']:.0f}",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("")
    lines.append(f"CPU of these {len(tries)} tries: {sum(t['cpu_s'] for t in tries):.0f} s.")
    return "\n".join(lines)


def _ci(pair: list[float], digits: int) -> str:
    mean, half = pair
    return f"{mean:.{digits}f} ± {half:.{digits}f}"


def alpha2_table(tries: list[dict]) -> str:
    lines = [
        "| try | [sim] set | seeds | α = 1: H̄/H_hi, C̄ | α = 2: H̄/H_hi | α = 2: C̄ "
        "| α = 2 − α = 1: H̄, C̄ | same orbit | lower and cheaper | within 5 % | passes "
        "| CPU s |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for t in tries:
        r = t["result"]
        cells = [
            t["label"],
            _settings(t["sim"]),
            str(t["seeds"]),
            f"{_ci(r['alpha1_h_fraction'], 3)}, {_ci(r['alpha1_c_bar'], 2)}",
            _ci(r["alpha2_h_fraction"], 3),
            _ci(r["alpha2_c_bar"], 2),
            f"{_ci(r['h_bar_difference'], 2)} px, {_ci(r['c_bar_difference'], 2)}",
            f"{r['same_orbit_seeds']} of {t['seeds']}",
            _yes(r["lower_and_cheaper"]),
            "H̄ " + _yes(r["h_within_5pct"]) + ", C̄ " + _yes(r["c_within_5pct"]),
            _yes(r["passes"]),
            f"{t['cpu_s']:.0f}",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("")
    lines.append(f"CPU of these {len(tries)} checks: {sum(t['cpu_s'] for t in tries):.0f} s.")
    return "\n".join(lines)


def reproduce_tables(results: dict) -> str:
    """`gyre reproduce`'s Table 1 on the rig, and its threshold sweep with R̄ at α = 1 and 2."""
    lines = [table1_markdown(results), "| θ (px) | H̄ | C̄ | R̄ (α = 1) | R̄ (α = 2) |"]
    lines.append("|---|---|---|---|---|")
    for row in results["oracle"]:
        h, c = row["h_bar"], row["c_bar"]
        theta = format_theta(from_json(row["theta"]))
        lines.append(f"| {theta} | {h:.2f} | {c:.2f} | {h - c:.2f} | {h - 2 * c:.2f} |")
    return "\n".join(lines)


def rewritten(doc: str) -> str:
    """The document with each table between its markers replaced by the records' table."""
    tables = {
        "calibration": calibration_table(json.loads(CALIBRATION.read_text())),
        "alpha2": alpha2_table(json.loads(ALPHA2.read_text())),
        "reproduce": reproduce_tables(json.loads(REPRODUCE.read_text())),
    }
    for name, (begin, end) in MARKERS.items():
        head, rest = doc.split(begin, 1)
        _, tail = rest.split(end, 1)
        doc = f"{head}{begin}\n{tables[name]}\n{end}{tail}"
    return doc


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--check", action="store_true", help="exit 1 if the doc is stale")
    args = parser.parse_args()
    doc = DOC.read_text()
    fresh = rewritten(doc)
    if args.check:
        sys.exit(0 if fresh == doc else 1)
    DOC.write_text(fresh)


if __name__ == "__main__":
    main()

"""The simulated rig's calibration (docs/calibration.md, the README): from the JSON that
`benchmarks/calibrate_sim.py --out` writes, the default rig's and each variant's. Calibration,
not evidence: these numbers were used to build the rig, and are kept apart from the study's."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from doc_numbers.registry import exists, floats, renderer

CRITERION_5 = 0.96  # θ / H_hi of the threshold policy criterion 5 sets against always-a1


def load(path: Path) -> dict[str, Any]:
    return json.loads(exists(path).read_text())


def _span(values: list[float | None], unit: str = "") -> str:
    known = [v for v in values if v is not None]
    missing = len(values) - len(known)
    low, high = min(known), max(known)
    text = f"{low:g}{unit}" if low == high else f"{low:g}–{high:g}{unit}"
    return text + (f" ({missing} of {len(values)} never)" if missing else "")


def _threshold(result: dict, fraction: float) -> dict[str, float]:
    for row in result["thresholds"]:
        if row["fraction"] == fraction:
            return row
    raise KeyError(f"no threshold at {fraction:g}·H_hi in the calibration")


def _gain(result: dict, alpha: float) -> float:
    """R of θ = 0.96·H_hi minus R of always-a1 at α."""
    policy, always = _threshold(result, CRITERION_5), _threshold(result, math.inf)
    return (policy["h_bar"] - alpha * policy["c_bar"]) - (always["h_bar"] - alpha * always["c_bar"])


def _paper_row(result: dict, alpha: float) -> dict[str, float]:
    return next(row for row in result["paper_thresholds"] if row["alpha"] == alpha)


@renderer("calibration.criteria")
def criteria_table(path: Path) -> str:
    """The criteria of section 3 and Table 1 against what the rig measured."""
    r = load(path)
    h_hi, seeds, policy_seeds = r["h_hi_px"], r["seeds"], r["policy_seeds"]
    firsts = r["climb"]["first_at_0.9_h_hi"]
    in_range = sum(f is not None and 3 <= f <= 6 for f in firsts)
    spread = r["spread"]
    ratio = spread["a1"]["residual_std_px"] / spread["a0"]["residual_std_px"]
    rows = [
        ("H_rest (what the vision reads of the ball at rest)", "–", f"{r['h_rest_px']:.2f} px"),
        (
            "1. H_hi = mean H̄ of a1 revolutions 10–40",
            "≈ 28 px",
            f"{h_hi:.2f} px (seed-to-seed std {r['h_hi_seed_std_px']:.2f})",
        ),
        (
            "1. first revolution with H̄ ≥ 0.9·H_hi",
            "3–6 in ≥ 90 % of seeds (paper: at least 4)",
            f"{_span(firsts)} ({in_range} of {seeds} seeds in 3–6)",
        ),
        (
            "1. revolutions within ±15 % of H_hi afterwards",
            "≥ 95 %",
            f"{r['climb']['within_15_percent'] * 100:.0f} %",
        ),
        (
            "2. weak ellipse (10, 15 notches), max H̄ in 50 revolutions",
            "< 0.7·H_hi",
            f"{r['weak_max_px']:.2f} px = {r['weak_max_px'] / h_hi:.2f}·H_hi",
        ),
        (
            "3. a0 revolutions from the high orbit until H̄ < H_rest + 0.2·(H_hi − H_rest)",
            "6–14 (paper: at least 8)",
            _span(r["decay"]["revolutions"]),
        ),
        (
            "4. probing a1^k a0^k a1^k a0^10: residual std of next H̄ from "
            f"{spread['band_px'][0]:.0f}–{spread['band_px'][1]:.0f} px",
            "a1 ≫ a0 (test: > 1.5×, 3 seeds)",
            f"a1 {spread['a1']['residual_std_px']:.2f} px, a0 "
            f"{spread['a0']['residual_std_px']:.2f} px (ratio {ratio:.1f})",
        ),
        (
            f"5. threshold policy θ = {CRITERION_5:g}·H_hi vs always-a1, R = H̄ − α·C̄ "
            f"({policy_seeds} seeds)",
            "wins at α = 1, 2 (test: by ≥ 0.5 and ≥ 2.0)",
            f"{_gain(r, 1.0):+.2f} at α = 1, {_gain(r, 2.0):+.2f} at α = 2 (table below)",
        ),
    ]
    for row in r["paper_thresholds"]:
        alpha = row["alpha"]
        measured = f"C̄ {row['c_bar']:.2f} (H̄ {row['h_bar'] / h_hi:.3f}·H_hi)"
        required = f"C̄ {row['paper_c_bar']:.2f} (H̄ {row['paper_h_bar_fraction']:.3f}·H_hi)"
        if alpha == 1.0:
            required += " (test: within 5 %)"
        met = abs(row["c_bar"] - row["paper_c_bar"]) <= 0.05 * row["paper_c_bar"]
        rows.append(
            (
                f"6. Table 1, α = {alpha:g} row: the paper's θ ({row['fraction']:.3f}·H_hi) on our "
                f"rig ({policy_seeds} seeds)",
                required,
                measured + ("" if met else ", not met"),
            )
        )
    lines = ["| criterion (paper) | required | measured |", "|---|---|---|"]
    lines += [f"| {a} | {b} | {c} |" for a, b, c in rows]
    return "\n".join(lines)


@renderer("calibration.thresholds")
def thresholds_table(path: Path) -> str:
    """Threshold policies' H̄, C̄ and R at α = 1, 2; the best R of each α in bold."""
    r = load(path)
    rows = r["thresholds"]
    best = {a: max(rows, key=lambda t: t["h_bar"] - a * t["c_bar"]) for a in (1.0, 2.0)}
    lines = ["| θ / H_hi | H̄ | C̄ | R(α=1) | R(α=2) |", "|---|---|---|---|---|"]
    for row in rows:
        name = "∞ (always a1)" if math.isinf(row["fraction"]) else f"{row['fraction']:.2f}"
        values = []
        for alpha in (1.0, 2.0):
            value = f"{row['h_bar'] - alpha * row['c_bar']:.2f}"
            values.append(f"**{value}**" if row is best[alpha] else value)
        lines.append(
            f"| {name} | {row['h_bar']:.2f} | {row['c_bar']:.2f} | " + " | ".join(values) + " |"
        )
    return "\n".join(lines)


@renderer("calibration.protocol")
def protocol(path: Path) -> str:
    r = load(path)
    return f"{r['seeds']} seeds; policy sweep over {r['policy_seeds']} seeds × 300 revolutions"


@renderer("calibration.gains")
def gains(path: Path) -> str:
    r = load(path)
    return f"{_gain(r, 1.0):+.2f} at α = 1 and {_gain(r, 2.0):+.2f} at α = 2"


@renderer("calibration.paper_row")
def paper_row(path: Path, alpha: str) -> str:
    """C̄ (and H̄ / H_hi) under the paper's θ of Table 1's row α."""
    r = load(path)
    row = _paper_row(r, floats(alpha)[0])
    return f"C̄ {row['c_bar']:.2f} (H̄ {row['h_bar'] / r['h_hi_px']:.3f}·H_hi)"


@renderer("calibration.costs")
def costs(path: Path, fractions: str) -> str:
    """C̄ of threshold policies at θ = these fractions of H_hi."""
    r = load(path)
    parts = [f"{_threshold(r, f)['c_bar']:.2f} at {f:g}·H_hi" for f in floats(fractions)]
    return "C̄ " + ", ".join(parts)


@renderer("calibration.best_against_paper")
def best_against_paper(path: Path, alpha: str) -> str:
    """R of the best threshold of the sweep against R under the paper's θ, at α."""
    r = load(path)
    a = floats(alpha)[0]
    best = max(r["thresholds"], key=lambda t: t["h_bar"] - a * t["c_bar"])
    paper = _paper_row(r, a)
    return (
        f"R {best['h_bar'] - a * best['c_bar']:.2f} at θ = {best['fraction']:g}·H_hi against "
        f"{paper['h_bar'] - a * paper['c_bar']:.2f} under the paper's θ, at C̄ "
        f"{best['c_bar']:.2f} against {paper['c_bar']:.2f}"
    )


@renderer("calibration.recovery")
def recovery(path: Path) -> str:
    """a1 revolutions to regain 0.9·H_hi after k revolutions of coasting."""
    r = load(path)
    parts = [
        f"{_span(row['a1'])} after k = {row['coast']} (from H̄ {row['low_px']:.1f} px)"
        for row in r["recovery"]
    ]
    return ", ".join(parts) + f", against {_span(r['climb']['first_at_0.9_h_hi'])} from rest"


@renderer("calibration.climb")
def climb(path: Path) -> str:
    return _span(load(path)["climb"]["first_at_0.9_h_hi"])


@renderer("calibration.patterns")
def patterns_table(path: Path) -> str:
    """Open-loop patterns after 20 revolutions of a1: H̄, C̄ and R at α = 1, 2."""
    rows = load(path)["patterns"]
    best = max(rows, key=lambda p: p["h_bar"] - 2 * p["c_bar"])
    lines = [
        "| pattern (repeated) | H̄ | C̄ | R̄ at α = 1 | R̄ at α = 2 |",
        "|---|---|---|---|---|",
    ]
    for row in rows:
        cells = [
            row["pattern"],
            f"{row['h_bar']:.2f}",
            f"{row['c_bar']:.2f}",
            f"{row['h_bar'] - row['c_bar']:.2f}",
            f"{row['h_bar'] - 2 * row['c_bar']:.2f}",
        ]
        if row is best:
            cells = [f"**{c}**" for c in cells]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


@renderer("calibration.lost_orbits")
def lost_orbits(path: Path) -> str:
    """The span of H̄ of the patterns that lose the orbit (H̄ below 0.8 of always-a1's)."""
    rows = load(path)["patterns"]
    top = next(p["h_bar"] for p in rows if p["pattern"] == "a1")
    lost = [p["h_bar"] for p in rows if p["h_bar"] < 0.8 * top]
    return f"{min(lost):.0f}–{max(lost):.0f} px"


VARIANT_COLUMNS = ("H_hi", "climb", "decay", "a1/a0 spread", "gain at α = 1, 2", "paper's θ: C̄")


@renderer("calibration.variants")
def variants_table(directory: Path) -> str:
    """Every variant of the rig tried, one JSON per try: what it changed and what it measured
    ("—" where the try did not measure a criterion)."""
    paths = sorted(exists(directory).glob("*.json"))
    lines = [
        "| try | changed | seeds | " + " | ".join(VARIANT_COLUMNS) + " |",
        "|---|---|---|" + "---|" * len(VARIANT_COLUMNS),
    ]
    for path in paths:
        r = load(path)
        changed = ", ".join(f"`{k}` = {v}" for k, v in r["overrides"].items())
        cells = [
            f"{r['h_hi_px']:.1f} px",
            _span(r["climb"]["first_at_0.9_h_hi"]) if "climb" in r else "—",
            _span(r["decay"]["revolutions"]) if "decay" in r else "—",
            (
                f"{r['spread']['a1']['residual_std_px'] / r['spread']['a0']['residual_std_px']:.1f}"
                if "spread" in r
                else "—"
            ),
            f"{_gain(r, 1.0):+.2f}, {_gain(r, 2.0):+.2f}" if "thresholds" in r else "—",
            (
                ", ".join(f"{row['c_bar']:.2f}" for row in r["paper_thresholds"])
                if "paper_thresholds" in r
                else "—"
            ),
        ]
        lines.append(
            f"| {path.stem} | {changed} | {r['seeds']}, {r['policy_seeds']} | "
            + " | ".join(cells)
            + " |"
        )
    return "\n".join(lines)


@renderer("calibration.cpu")
def cpu(path: Path) -> str:
    return f"{load(path)['cpu_s'] / 60:.1f} CPU-minutes"

"""The benchmarks' figures (the README's speed table and the numbers quoted beside it), from
benchmarks/results.json as `make bench` records it."""

from __future__ import annotations

import json
import math
import statistics
from collections.abc import Callable
from pathlib import Path

import numpy as np
from scipy import stats

from app.storage.video_encoder import DEFAULT_PRESET
from doc_numbers.registry import exists, renderer

Row = tuple[str, str, str, Callable[[dict], tuple[str, bool]]]


def _sim(r: dict) -> tuple[str, bool]:
    per_frame_us = 1000 / 8
    text = (
        f"{r['sim_x_real_time']:.0f}× ({r['sim_ms_per_revolution']:.2f} ms per 720 ms revolution;"
        f" CPU: physics {r['sim_physics_cpu_ms']:.2f} ms, render "
        f"{r['sim_render_cpu_ms'] * per_frame_us:.0f} µs and detect "
        f"{r['sim_detect_cpu_ms'] * per_frame_us:.0f} µs per frame)"
    )
    return text, r["sim_ms_per_revolution"] <= 2.4


def _sim_cli(r: dict) -> tuple[str, bool]:
    text = (
        f"{r['cli_x_real_time']:.0f}× ({r['cli_wall_s']:.2f} s; CPU {r['cli_cpu_s']:.2f} s = "
        f"{r['cli_cpu_x_real_time']:.0f}×)"
    )
    return text, r["cli_x_real_time"] >= r["cli_target_x_real_time"]


def _vision(size: str, target_ms: float) -> Callable[[dict], tuple[str, bool]]:
    def cell(r: dict) -> tuple[str, bool]:
        v = r[f"vision_{size}"]
        text = (
            f"{v['windowed_ms']:.3f} ms (whole frame {v['whole_ms']:.3f} ms); "
            f"{v['mismatches']} detections differ"
        )
        return text, v["windowed_ms"] <= target_ms and v["mismatches"] == 0

    return cell


def _reproduce(r: dict) -> tuple[str, bool]:
    text = f"{r['wall_s']:.1f} s ({r['workers']} workers, {r['oracle_thresholds']} oracle θ)"
    return text, r["wall_s"] <= 30.0


def _api_fit(r: dict) -> tuple[str, bool]:
    text = (
        f"first {r['first_s']:.2f} s, p50 {r['p50_s']:.2f} s, max {r['max_s']:.2f} s over "
        f"{r['calls']} calls (without the warm-up: first {r['first_without_warm_up_s']:.2f} s)"
    )
    return text, r["max_s"] <= 0.5


def _fit_scale(r: dict) -> tuple[str, bool]:
    full, fifth = r["full"], r["fifth"]
    server_mb = max(full["server_peak_rss_mb"], fifth["server_peak_rss_mb"])
    text = (
        f"{full['wall_s']:.1f} s ({full['cpu_s']:.1f} CPU s), 200,000: {fifth['wall_s']:.1f} s "
        f"({fifth['cpu_s']:.1f} CPU s); peak RSS server {server_mb:.0f} MB, fit worker "
        f"{full['worker_peak_rss_mb']:.0f} MB"
    )
    return text, r["met"]


def _service(r: dict) -> tuple[str, bool]:
    runs = r["runs"]
    per_run = ", ".join(f"{run['tick_error_p99_ms']:.2f}" for run in runs)
    rig_p99 = ", ".join(f"{run['rig_p99_ms']:.1f}" for run in runs)
    text = (
        f"{len(runs)} runs in a row: tick period error p99 {per_run} ms (max "
        f"{max(run['tick_error_max_ms'] for run in runs):.1f}), overruns "
        f"{', '.join(str(run['overruns']) for run in runs)}; `GET /api/rig` p99 "
        f"{rig_p99} ms; RSS growth ≤ "
        f"{max(run['rss_growth_mb'] for run in runs):.1f} MB; in the worst run "
        f"{r['jpeg_encodings']} JPEG encodings for {r['frames']} frames, "
        f"{r['mjpeg_parts_received']} sent; loop thread {r['scheduling']}"
    )
    return text, r["met"]


def _fit_load(r: dict) -> tuple[str, bool]:
    answers = ", ".join(f"{n} × {code}" for code, n in r["answers"].items())
    text = (
        f"{answers}; {r['revolutions_done']} revolutions, {r['transitions_recorded']} stored, "
        f"≥ {r['revolutions_broadcast_min']} to each viewer; e-stop: {r['estop_reason'] or 'none'};"
        f" tick error p99 {r['tick_error_p99_ms']:.2f} ms (max {r['tick_error_max_ms']:.1f})"
    )
    return text, r["met"]


# Issue 24: the video leaves the loop's tick error "unchanged within noise", and drops no frame.
# The benchmark runs rounds of two servers back to back, one with video and one without (on, off,
# then off, on: ABBA), and a round's rise is its on − off. This machine's noise comes in spells of
# the host's that last a minute or two and hit whichever side runs then (p99 from 0.33 ms to
# 1.8 ms), and each spell widens a mean's standard error until no comparison passes or fails on
# evidence; so the rise is judged by its median over the rounds and that median's
# distribution-free 95 % interval (the sign test's), which spells in a few rounds do not move.
# Unchanged: the interval's top stays within VIDEO_TICK_ERROR_MS, so a noisy run cannot pass for
# an unchanged one; overruns: the interval of their rise reaches down to 0. Six rounds are the
# fewest that give an interval; twelve leave out each end's two most extreme rounds, twenty-four
# each end's six. At 20× the rounds are 20 s, so that 24 of them take the time 12 of 60 s took.
VIDEO_TICK_ERROR_MS = 0.2


VIDEO_TARGET = (
    f"the median round's tick error p99 rise with video, top of its 95 % interval, ≤ "
    f"{VIDEO_TICK_ERROR_MS} ms; overruns' rise not above 0 beyond its interval; 0 frames dropped"
)


def median_rise(on: list[float], off: list[float]) -> tuple[float, float, float]:
    """The median of the rounds' rises on − off and its 95 % sign-test interval (NaN bounds
    where there are too few rounds for one)."""
    rises = np.subtract(on, off)
    interval = stats.quantile_test(rises, q=0, p=0.5).confidence_interval(0.95)
    return float(np.median(rises)), float(interval.low), float(interval.high)


def _rise(rise: float, low: float, high: float, unit: str, digits: int) -> str:
    interval = (
        "too few rounds for an interval"
        if math.isnan(low)
        else f"[{low:+.{digits}f}, {high:+.{digits}f}]"
    )
    return f"a rise of {rise:+.{digits}f}{unit} {interval}"


def video_ticks(r: dict) -> tuple[str, bool]:
    on_runs, off_runs = r["tick_error_p99_ms_video_on_runs"], r["tick_error_p99_ms_video_off_runs"]
    rise, low, high = median_rise(on_runs, off_runs)
    overruns = r["overruns_video_on_runs"], r["overruns_video_off_runs"]
    overrun_rise, overrun_low, overrun_high = median_rise(*overruns)
    text = (
        f"{len(on_runs)} rounds: tick error p99 {statistics.median(on_runs):.2f} ms with video, "
        f"{statistics.median(off_runs):.2f} ms without (medians; max "
        f"{r['tick_error_max_ms_video_on']:.1f} and {r['tick_error_max_ms_video_off']:.1f}), "
        f"{_rise(rise, low, high, ' ms', 3)}; overruns {statistics.median(overruns[0]):.0f} and "
        f"{statistics.median(overruns[1]):.0f} per run, "
        f"{_rise(overrun_rise, overrun_low, overrun_high, '', 0)}; "
        f"{r['video_dropped_frames']} frames dropped by the encoder"
    )
    met = high <= VIDEO_TICK_ERROR_MS and overrun_low <= 0
    return text, met and r["video_dropped_frames"] == 0


def _video_codec(r: dict) -> tuple[str, bool]:
    ours, opencv = r["pyav_h264_444"], r["opencv_mp4v"]
    text = (
        f"{ours['encode_ms_per_frame']:.2f} ms per frame (640 × 480: "
        f"{r['pyav_h264_444_640x480']['encode_ms_per_frame']:.1f} ms), "
        f"{ours['mb_per_rig_hour']:.0f} MB per hour; H off by ≤ {ours['max_h_error_px']:.2f} px, "
        f"{ours['ok_flips']} detections flip ({ours['ties']} ties of {r['frames']} frames left "
        f"out); OpenCV's mp4v: {opencv['encode_ms_per_frame']:.2f} ms, "
        f"{opencv['max_h_error_px']:.2f} px"
    )
    met = ours["encode_ms_per_frame"] <= 5 and ours["max_h_error_px"] <= 0.5
    return text, met and ours["ok_flips"] == 0


def _fit(key: str, target_s: float) -> Callable[[dict], tuple[str, bool]]:
    return lambda r: (f"{r[key]:.3f} s", r[key] <= target_s)


ROWS: list[Row] = [
    ("simulated rig with rendering and vision, one core", "≥ 300× (≤ 2.4 ms)", "sim_speed", _sim),
    (
        "`gyre sim` of 2,000 revolutions with `--json`, start-up included, one core",
        "≥ 400× (≤ 3.6 s)",
        "sim_speed",
        _sim_cli,
    ),
    ("vision, 160×120", "≤ 0.1 ms per frame", "vision_speed", _vision("160x120", 0.1)),
    ("vision, 640×480 render", "≤ 1 ms per frame", "vision_speed", _vision("640x480", 1.0)),
    ("`gyre reproduce`, full", "≤ 30 s", "reproduce_time", _reproduce),
    ("`POST /api/models`, paper's exploration, 5 seeds", "≤ 0.5 s", "api_fit", _api_fit),
    (
        "fit of 504 transitions, N_s = 10, 5 seeds (exact k-means on H̄)",
        "≤ 0.2 s",
        "fit_speed",
        _fit("paper_fit_s", 0.2),
    ),
    (
        "policy iteration, 1,000 states, 2 actions",
        "≤ 1 s",
        "fit_speed",
        _fit("policy_iteration_1000_states_s", 1.0),
    ),
    ("fit of 10⁶ transitions, N_s = 10, 5 seeds", "≤ 10 s", "fit_speed", _fit("large_fit_s", 10.0)),
    (
        "`POST /api/models` on 10⁶ stored transitions, the UI's settings (N_s = 10, 5 seeds), "
        "SQLite",
        "≤ 5 s (200,000: ≤ 1.5 s), server peak RSS ≤ 300 MB",
        "fit_scale",
        _fit_scale,
    ),
    (
        "the same on PostgreSQL",
        "≤ 5 s (200,000: ≤ 1.5 s), server peak RSS ≤ 300 MB",
        "fit_scale_postgresql",
        _fit_scale,
    ),
    (
        "BallSwing-v0 steps, one core",
        "≥ 300 per s",
        "env_speed",
        lambda r: (f"{r['env_steps_per_s']:.0f} per s", r["env_steps_per_s"] >= 300),
    ),
    (
        "loop at real time, each run's video on, 100 WebSocket + 20 MJPEG clients, 10 × `GET "
        "/api/rig` at 20 Hz, 60 s, three runs in a row (`service_timing.py --video on --clients "
        "100 --mjpeg 20 --pollers 10 --repeat 3`)",
        "in every run: p99 ≤ 1 ms, 0 overruns, ≤ 1 encoding per frame, RSS ≤ +20 MB, `GET "
        "/api/rig` p99 ≤ 10 ms",
        "service_timing",
        _service,
    ),
    (
        "each run's video on and off, the loop at real time under the same viewers, rounds of 60 s "
        "(on, off, off, on, on, off, …)",
        VIDEO_TARGET,
        "service_timing_video",
        video_ticks,
    ),
    (
        "the same at `--sim-speed 20`, no viewers, rounds of 20 s "
        "(`service_timing.py --sim-speed 20 --clients 0 --mjpeg 0 --pollers 1 --poll-hz 1 "
        "--duration 20 --rounds 24`)",
        VIDEO_TARGET,
        "service_timing_video_x20",
        video_ticks,
    ),
    (
        "video of a run, 160 × 120, H.264 4:4:4 (PyAV), the camera's frames decoded again",
        "≤ 5 ms per frame; H within 0.5 px, no detection flips (ties left out)",
        "video_codecs",
        _video_codec,
    ),
    (
        "25 concurrent fits on 200 000 stored transitions, an exploration at real time, "
        "50 WebSocket clients",
        "201, 202 or 429 only; 0 revolutions lost; no e-stop; tick error p99 ≤ 1 ms",
        "fit_load",
        _fit_load,
    ),
]


def load(path: Path) -> dict:
    return json.loads(exists(path).read_text())


@renderer("bench.speed_table")
def speed_table(path: Path) -> str:
    """Each target, what was measured, and whether it was met."""
    speed = {benchmark for _, _, benchmark, _ in ROWS}
    results = {name: r for name, r in load(path).items() if name in speed}
    lines = ["| what | target | measured | met |", "|---|---|---|---|"]
    for what, target, benchmark, cell in ROWS:
        if benchmark in results:
            measured, met = cell(results[benchmark])
            verdict = "yes" if met else "**no**"
        else:
            measured, verdict = "not measured", "–"
        lines.append(f"| {what} | {target} | {measured} | {verdict} |")
    loads = sorted({r["load_average_1min"] for r in results.values()})
    days = sorted({r["measured_at"][:10] for r in results.values()})
    lines.append("")
    lines.append(
        f"Measured by `make bench` and its scripts on {' and '.join(days)} (UTC; each figure's "
        f"time is in `benchmarks/results.json`) on {next(iter(results.values()))['cpus']} "
        f"CPUs, 1-minute load average {loads[0]:g}–{loads[-1]:g} while they ran"
        f"{_steal(results)}."
        if results
        else "Not measured yet: run `make bench`."
    )
    return "\n".join(lines)


def _steal(results: dict[str, dict]) -> str:
    """The host's steal of CPU time, where the benchmarks recorded it (those before did not)."""
    stolen = {n: r["cpu_steal_percent"] for n, r in results.items() if "cpu_steal_percent" in r}
    if not stolen:
        return ""
    worst = max(stolen, key=stolen.get)
    if len(stolen) == 1:
        return (
            f"; while {worst} ran the host took {stolen[worst]:g} % of the CPU time for other VMs "
            "(steal; the others were measured before it was recorded)"
        )
    low = min(stolen.values())
    return (
        f"; the host took {low:g}–{stolen[worst]:g} % of the CPU time for other VMs (steal, "
        f"recorded in {len(stolen)} of them; most in {worst})"
    )


@renderer("bench.db_growth")
def db_growth(path: Path) -> str:
    r = load(path)["db_growth"]
    return (
        f"{r['db_mb_per_1000_revolutions']:.2f} MB per 1000 revolutions, "
        f"{r['db_mb_per_rig_hour']:.1f} MB per hour of rig time"
    )


@renderer("bench.export_speed")
def export_speed(path: Path) -> str:
    """What exporting the paper's exploration costs in each format (export_speed)."""
    r = load(path)["export_speed"]
    names = {"lerobot": "as LeRobot", "mcap": "as MCAP", "parquet": "as Gyre's dataset"}
    return f"{r['frames']:,} frames: " + ", ".join(
        f"{names[name]} {r[name]['wall_s']:.1f} s ({r[name]['ms_per_frame']:.2f} ms a frame, "
        f"{r[name]['mb']:.0f} MB)"
        for name in names
    )


@renderer("bench.video_growth")
def video_growth(path: Path) -> str:
    """The video's bytes per frame and per hour (db_growth), and at a USB camera's 640 × 480
    (video_codecs)."""
    results = load(path)
    r, large = results["db_growth"], results["video_codecs"]["pyav_h264_444_640x480"]
    return (
        f"{r['video_kb_per_frame']:.1f} kB a frame of the simulated 160 × 120 camera, "
        f"{r['video_mb_per_rig_hour']:.0f} MB per hour of rig time; at 640 × 480 "
        f"{large['mb_per_rig_hour']:.0f} MB per hour"
    )


@renderer("bench.video_presets")
def video_presets(path: Path) -> str:
    """What x264's presets cost and keep on the simulated camera (video_codecs)."""
    presets = load(path)["video_codecs"]["presets"]
    return "; ".join(
        f"{name}{' (the default)' if name == DEFAULT_PRESET else ''} "
        f"{r['encode_ms_per_frame']:.2f} ms a frame and {r['mb_per_rig_hour']:.0f} MB per hour, "
        f"H off by ≤ {r['max_h_error_px']:.2f} px, {r['ok_flips']} detections flip"
        for name, r in sorted(presets.items(), key=lambda item: item[1]["encode_ms_per_frame"])
    )


@renderer("bench.fit_scale")
def fit_scale(path: Path) -> str:
    r = load(path)["fit_scale"]
    full, fifth = r["full"], r["fifth"]
    return (
        f"{full['wall_s']:.0f} s wall and {full['cpu_s']:.0f} CPU-seconds on {r['cpus']} cores at "
        f"load average {r['load_average_1min']:g}, with peak RSS "
        f"{full['server_peak_rss_mb']:.0f} MB in the server and "
        f"{full['worker_peak_rss_mb']:.0f} MB in the fit worker ({fifth['wall_s']:.0f} s for "
        f"{fifth['transitions']:,})"
    )


@renderer("bench.queue_wait")
def queue_wait(path: Path, ahead: str) -> str:
    """How long a fit waits behind `ahead` fits of 200 000 transitions (fit_scale's fifth)."""
    r = load(path)["fit_scale"]["fifth"]
    return f"about {int(ahead) * r['wall_s']:.0f} s at {r['transitions']:,} transitions"


@renderer("bench.sim_speed")
def sim_speed(path: Path) -> str:
    r = load(path)["sim_speed"]
    per_frame_us = 1000 / 8
    return (
        f"{r['sim_ms_per_revolution']:.2f} ms per 720 ms revolution on one core "
        f"({r['sim_x_real_time']:.0f}× real time; CPU: physics {r['sim_physics_cpu_ms']:.2f} ms, "
        f"render {r['sim_render_cpu_ms'] * per_frame_us:.0f} µs and detect "
        f"{r['sim_detect_cpu_ms'] * per_frame_us:.0f} µs per frame), measured at "
        f"{r['measured_at'][:10]} at load average {r['load_average_1min']:g}"
    )


@renderer("bench.settle")
def settle(path: Path) -> str:
    r = load(path)["settle"]
    return (
        f"H̄ p95 {r['rest_h_bar_p95_px']:.1f} px (max {r['rest_h_bar_max_px']:.1f}), and a ball "
        f"left on the a1 orbit settles after {min(r['revolutions_to_band'])}–"
        f"{max(r['revolutions_to_band'])} revolutions of hold (seeds 0–{r['seeds'] - 1})"
    )

"""Every generated number of README.md and docs/*.md is what its committed artifact gives.

A block is `<!-- generated: NAME … from PATH -->…<!-- end -->` (doc_numbers/blocks.py); `make
docs` rewrites them all. These tests re-render each block from its artifact and fail on any
difference, on a missing artifact and on a block no renderer knows.
"""

import itertools
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from doc_numbers.benchmarks import video_ticks
from doc_numbers.blocks import BlockError, blocks_of
from doc_numbers.documents import ROOT, UnknownRenderer, all_blocks, documents, render, stale
from doc_numbers.registry import RENDERERS

BLOCKS = all_blocks()


@pytest.mark.parametrize("block", BLOCKS, ids=str)
def test_a_generated_block_is_what_its_artifact_gives(block):
    assert (ROOT / block.artifact).exists(), f"{block}: the artifact {block.artifact} is missing"
    assert block.content == render(block), f"{block} is stale: run make docs"


def test_the_docs_hold_blocks_of_every_source_and_every_renderer_is_used():
    used = {block.name for block in BLOCKS}
    assert used == set(RENDERERS), f"renderers no document uses: {set(RENDERERS) - used}"
    sources = {block.artifact.split("/")[0] for block in BLOCKS}
    assert {"docs", "benchmarks"} <= sources
    assert {path.name for path in documents()} >= {
        "README.md",
        "study.md",
        "calibration.md",
        "sample_efficiency.md",
    }


def copy_of_the_docs(tmp_path: Path) -> Path:
    """README.md and docs/*.md with every artifact they name, under tmp_path."""
    for path in documents():
        target = tmp_path / path.relative_to(ROOT)
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(path.read_text())
    for block in BLOCKS:
        source, target = ROOT / block.artifact, tmp_path / block.artifact
        target.parent.mkdir(parents=True, exist_ok=True)
        if source.is_dir():
            shutil.copytree(source, target, dirs_exist_ok=True)
        elif not target.exists():
            target.write_bytes(source.read_bytes())
    return tmp_path


def test_a_number_changed_by_hand_is_caught(tmp_path):
    root = copy_of_the_docs(tmp_path)
    readme = root / "README.md"
    table = next(b for b in blocks_of(readme) if b.name == "reproduce.table1")
    start, end = table.span
    text = readme.read_text()
    content = text[start:end]
    changed = content.replace("24.55", "24.65", 1)
    assert changed != content
    readme.write_text(text[:start] + changed + text[end:])
    assert [s.block.name for s in stale(root)] == ["reproduce.table1"]


def test_an_artifact_changed_is_caught_and_a_missing_one_fails(tmp_path):
    root = copy_of_the_docs(tmp_path)
    results = root / "benchmarks" / "results.json"
    figures = json.loads(results.read_text())
    figures["db_growth"]["db_mb_per_1000_revolutions"] += 9.0
    results.write_text(json.dumps(figures))
    assert "bench.db_growth" in {s.block.name for s in stale(root)}
    results.unlink()
    with pytest.raises(FileNotFoundError, match=r"results\.json"):
        stale(root)


def test_a_block_without_its_end_is_refused(tmp_path):
    page = tmp_path / "page.md"
    page.write_text("a\n<!-- generated: bench.db_growth from benchmarks/results.json -->0.96 MB\n")
    with pytest.raises(BlockError, match="line 2"):
        blocks_of(page)


def test_a_block_no_renderer_knows_is_refused(tmp_path):
    page = tmp_path / "page.md"
    page.write_text("<!-- generated: bench.nothing from benchmarks/results.json -->1<!-- end -->\n")
    (block,) = blocks_of(page)
    with pytest.raises(UnknownRenderer, match=r"bench\.nothing"):
        render(block)


def synthetic_study(tmp_path: Path, gain: float) -> Path:
    """cells.csv, oracle.csv and settings.json of H̄ alone and H̄ + phase under two schemes,
    10 seeds, the phase's R̄ `gain` above H̄'s on every seed (each seed's rig its own)."""
    import pyarrow as pa
    import pyarrow.csv

    rows, rig = [], np.random.default_rng(0).normal(0.0, 0.3, 10)
    for seed, exploration in itertools.product(range(10), ("probing", "random")):
        for features in ("h_bar", "h_bar+phase_cos+phase_sin"):
            for alpha in (1.0, 2.0):
                r_bar = 24.0 + rig[seed] + (gain if features != "h_bar" else 0.0)
                rows.append(
                    {
                        "learner": "model_based",
                        "features": features,
                        "grounding": "kmeans",
                        "n_states": 10,
                        "exploration": exploration,
                        "budget": 2,
                        "alpha": alpha,
                        "seed": seed,
                        "r_bar": r_bar,
                        "h_bar": 27.0,
                        "c_bar": 2.5,
                        "regret": 0.5,
                        "r_hat_error": 0.01,
                        "best_r_bar": 24.5,
                        "transitions": 530,
                        "cpu_seconds": 6.0,
                    }
                )
    oracle = [
        {"seed": s, "theta": t, "h_bar": h, "c_bar": c, "cpu_seconds": 2.0}
        for s in range(10)
        for t, h, c in ((27.0, 27.0, 2.5), (math.inf, 28.0, 5.0))
    ]
    pyarrow.csv.write_csv(pa.Table.from_pylist(rows), tmp_path / "cells.csv")
    pyarrow.csv.write_csv(pa.Table.from_pylist(oracle), tmp_path / "oracle.csv")
    (tmp_path / "settings.json").write_text(json.dumps({"cells": len(rows)}))
    return tmp_path


@pytest.mark.parametrize(
    "gain, words", [(1.0, "beats it"), (0.0, "ties it"), (-1.0, "loses to it")]
)
def test_a_richer_state_is_judged_by_its_paired_ci(tmp_path, gain, words):
    sentence = RENDERERS["study.verdicts"](synthetic_study(tmp_path, gain), which="features")
    assert f"with random actions, H̄ + phase (kmeans, N_s = 10) {words}" in sentence
    assert "CPU-minutes" in RENDERERS["study.cost"](tmp_path) and "every cell" in (
        RENDERERS["study.cost"](tmp_path)
    )


def video_comparison(on: list[float], off: list[float], overruns=None) -> dict:
    overruns = overruns or ([5] * len(on), [5] * len(off))
    return {
        "tick_error_p99_ms_video_on_runs": on,
        "tick_error_p99_ms_video_off_runs": off,
        "tick_error_max_ms_video_on": max(on),
        "tick_error_max_ms_video_off": max(off),
        "overruns_video_on_runs": overruns[0],
        "overruns_video_off_runs": overruns[1],
        "video_dropped_frames": 0,
    }


QUIET = [0.33, 0.32, 0.34, 0.33, 0.35, 0.32, 0.33, 0.34, 0.32, 0.33, 0.34, 0.33]
SPELLS = {2: 1.8, 3: 1.05, 7: 0.97, 8: 1.72}  # a minute of the host's noise: either side's run


def with_spells(runs: list[float], at: dict[int, float]) -> list[float]:
    return [at.get(i, p99) for i, p99 in enumerate(runs)]


@pytest.mark.parametrize(
    "on, off, overruns, met",
    [
        (QUIET, QUIET[::-1], None, True),  # alike
        ([p + 0.3 for p in QUIET], QUIET, None, False),  # a clear rise
        (with_spells(QUIET, {3: 1.05, 7: 0.97}), with_spells(QUIET, {2: 1.8, 8: 1.72}), None, True),
        (with_spells(QUIET, SPELLS), QUIET, None, False),  # the spells all on one side
        (QUIET[:3], QUIET[:3][::-1], None, False),  # too few rounds to tell
        (QUIET, QUIET, ([12] * 12, [6] * 12), False),  # overruns
    ],
)
def test_video_on_passes_for_unchanged_only_where_its_rounds_bound_the_rise(on, off, overruns, met):
    assert video_ticks(video_comparison(on, off, overruns))[1] is met

"""Recorded revolutions as a transition database: conversion from loop events, and CSV files."""

from __future__ import annotations

import csv
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from app.control.events import RevolutionEvent
from app.control.programs import ACTION_NAMES
from app.learning.transitions import TransitionSet
from app.vision.features import FEATURE_NAMES

BOOKKEEPING_COLUMNS = ("run", "index", "action", "cost", "valid")


def transitions_from_revolutions(
    runs: Sequence[Sequence[RevolutionEvent]], feature_names: Sequence[str] = ("h_bar",)
) -> TransitionSet:
    """One transition per revolution with the named features (the paper's: H̄ alone); run ids
    are positions in `runs`."""
    rows = [(run_id, r) for run_id, revolutions in enumerate(runs) for r in revolutions]
    if not rows:
        raise ValueError("no revolutions recorded")
    return TransitionSet(
        start=np.array([r.start.vector(feature_names) for _, r in rows]),
        action=np.array([ACTION_NAMES.index(r.action) for _, r in rows]),
        features=np.array([r.features.vector(feature_names) for _, r in rows]),
        cost=np.array([r.cost for _, r in rows]),
        run=np.array([run_id for run_id, _ in rows]),
        index=np.array([r.index for _, r in rows]),
        valid=np.array([r.valid for _, r in rows], dtype=bool),
    )


def write_transitions_csv(
    transitions: TransitionSet, path: Path, feature_names: Sequence[str] = FEATURE_NAMES
) -> None:
    """Write one row per transition: bookkeeping, then start_<feature>…, then <feature>…."""
    if transitions.n_features != len(feature_names):
        raise ValueError(f"{transitions.n_features} features but names {tuple(feature_names)}")
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(
            [*BOOKKEEPING_COLUMNS, *(f"start_{n}" for n in feature_names), *feature_names]
        )
        for i in range(len(transitions)):
            writer.writerow(
                [
                    int(transitions.run[i]),
                    int(transitions.index[i]),
                    ACTION_NAMES[int(transitions.action[i])],
                    float(transitions.cost[i]),
                    int(bool(transitions.valid[i])),
                    *(_cell(v) for v in transitions.start[i]),
                    *(_cell(v) for v in transitions.features[i]),
                ]
            )


def read_transitions_csv(path: Path, feature_names: Iterable[str] = ("h_bar",)) -> TransitionSet:
    """Read a transitions CSV, keeping the named features (H̄ first); errors name the row."""
    names = tuple(feature_names)
    with path.open(newline="") as handle:
        reader = csv.DictReader(handle)
        missing = set(BOOKKEEPING_COLUMNS) - set(reader.fieldnames or ())
        missing |= {c for n in names for c in (n, f"start_{n}")} - set(reader.fieldnames or ())
        if missing:
            raise ValueError(f"{path}: missing columns {sorted(missing)}")
        columns: dict[str, list] = {k: [] for k in BOOKKEEPING_COLUMNS}
        start, features = [], []
        for line, row in enumerate(reader, start=2):
            try:
                columns["run"].append(int(row["run"]))
                columns["index"].append(int(row["index"]))
                columns["action"].append(ACTION_NAMES.index(row["action"]))
                columns["cost"].append(float(row["cost"]))
                columns["valid"].append(row["valid"].strip() in ("1", "true", "True"))
                start.append([float(row[f"start_{n}"] or "nan") for n in names])
                features.append([float(row[n] or "nan") for n in names])
            except ValueError as error:
                raise ValueError(f"{path}, line {line}: {error}") from None
    if not start:
        raise ValueError(f"{path}: no transitions")
    return TransitionSet(
        start=np.array(start),
        action=np.array(columns["action"]),
        features=np.array(features),
        cost=np.array(columns["cost"]),
        run=np.array(columns["run"]),
        index=np.array(columns["index"]),
        valid=np.array(columns["valid"], dtype=bool),
    )


def _cell(value: float) -> str:
    return "" if not np.isfinite(value) else f"{value:.4f}"

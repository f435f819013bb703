"""What one fit does in the fit worker process: read its transitions, fit, store the model.

The server's process never holds a fit's transitions: reading 200 000 rows into arrays and
pickling them to the worker held the GIL for tens of milliseconds at a time, and the control
loop's thread waits for the GIL like any other (benchmarks/fit_load.py).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from functools import cache
from typing import Any

from sqlalchemy.orm import sessionmaker

from app.learning.errors import FitInputError
from app.learning.fit import fit_model
from app.learning.grounding import GroundingMethod
from app.progress import SILENT, Progress
from app.storage import queries
from app.storage.db import make_engine, make_session_factory
from app.storage.models import ModelRow
from app.storage.provenance import code_version, transitions_digest
from app.vision.features import MissingFeature, feature_columns


@cache
def worker_sessions(db_url: str) -> sessionmaker:
    """The worker's own engine, one per database, kept for the worker's next jobs."""
    return make_session_factory(make_engine(db_url))


def fit_and_store(
    db_url: str,
    inputs: Mapping[str, Any],
    up_to: Mapping[int, int],
    progress: Progress = SILENT,
) -> int:
    """Fit the request `inputs` (FitRequest.inputs) on its runs' transitions up to the last
    index `up_to` names per run, store the model with its provenance; the model's id.

    FitInputError names the request's parameter a refused fit is about (a feature a run lacks
    is "features"); a ValueError is the recorded data's own."""
    run_ids: Sequence[int] = inputs["run_ids"]
    sessions = worker_sessions(db_url)
    with sessions() as session:
        try:
            transitions = queries.transition_set(session, run_ids, inputs["features"], up_to)
        except MissingFeature as error:
            raise FitInputError("features", str(error)) from None
    method: GroundingMethod = inputs["method"]
    fitted = fit_model(
        transitions,
        inputs["alpha"],
        inputs["n_states"],
        method,
        tuple(inputs["seeds"]),
        progress=progress,
        features=feature_columns(inputs["features"]),
    )
    read = {"count": len(transitions), "sha256": transitions_digest(transitions)}
    provenance = {"gyre": code_version(), "inputs": dict(inputs), "transitions": read}
    with sessions.begin() as session:
        rigs = queries.rigs_of(session, run_ids)
        row = ModelRow.of_fit(fitted, inputs, run_ids, rigs, provenance)
        session.add(row)
        session.flush()
        return row.id

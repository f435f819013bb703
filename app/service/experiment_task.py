"""What one experiment does in its worker process: the paper's experiment (`run_experiment`, the
pipeline of `gyre reproduce`) on the simulated rig, its progress and findings stored as each step
completes, each α's model stored as an ordinary model with a policy made of it."""

from __future__ import annotations

import math
import time
from typing import Any

from sqlalchemy import update
from sqlalchemy.orm import sessionmaker

from app.experiments.reproduce import ALPHAS, ReproduceSettings, run_experiment
from app.learning import FittedModel, TransitionSet
from app.learning.jsonable import to_json
from app.rig.config import RigConfig
from app.service.fit_task import worker_sessions
from app.service.policies import model_policy
from app.storage.models import ExperimentRow, ModelRow
from app.storage.provenance import code_version, transitions_digest

# Steps within a stage are stored at most this often (a quick exploration counts revolutions);
# a stage's first and last step always are.
PROGRESS_WRITE_S = 0.25


def run_and_store(
    db_url: str, experiment_id: int, seed: int, settings: ReproduceSettings, config: RigConfig
) -> None:
    """Run experiment `experiment_id` (a stored ExperimentRow) and store what it finds."""
    store = ExperimentStore(worker_sessions(db_url), experiment_id, seed, settings)
    run_experiment(seed, settings, progress=store, findings=store, config=config)
    store.close_stage()


def json_safe(value: Any) -> Any:
    """results as JSON stores it: a float that is not finite by `to_json` ("inf", NaN as null),
    the tuples of the settings as lists."""
    if isinstance(value, dict):
        return {key: json_safe(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(item) for item in value]
    if isinstance(value, float) and not math.isfinite(value):
        return to_json(value)
    return value


class ExperimentStore:
    """The experiment's Progress and Findings, each an update of its row."""

    def __init__(
        self, sessions: sessionmaker, experiment_id: int, seed: int, settings: ReproduceSettings
    ) -> None:
        self._sessions = sessions
        self._id = experiment_id
        self._seed = seed
        self._settings = settings
        self._started = time.monotonic()
        self._stages: list[dict[str, Any]] = []
        self._done = 0
        self._total = 0
        self._written = 0.0
        self._transitions: dict[str, Any] = {}

    # ----- Progress -----
    def start(self, phase: str, total: int) -> None:
        self.close_stage()
        self._stages.append({"name": phase, "total": total, "started_s": self._elapsed_s()})
        self._done, self._total = 0, total
        self._write(stage=phase, total=total, stages=self._stages)

    def advance(self, steps: int = 1, stage: str | None = None) -> None:
        self._done += steps
        if self._done >= self._total or time.monotonic() - self._written >= PROGRESS_WRITE_S:
            self._write()

    def close_stage(self) -> None:
        """The stage begun last has ended (the next begins, or the experiment ends)."""
        if self._stages and "ended_s" not in self._stages[-1]:
            self._stages[-1]["ended_s"] = self._elapsed_s()
            self._write(stages=self._stages)

    # ----- Findings -----
    def explored(self, results: dict, transitions: TransitionSet) -> None:
        self._transitions = {"count": len(transitions), "sha256": transitions_digest(transitions)}
        self._write(results=json_safe(results))

    def fitted(self, results: dict, alpha: float, model: FittedModel) -> None:
        """Store the model, and a policy of it for this rig, with the experiment as provenance."""
        inputs = {  # as a fit's request: the exploration was the experiment's, not stored runs
            "run_ids": [],
            "alpha": alpha,
            "n_states": self._settings.n_states,
            "method": model.method,
            "seeds": list(self._settings.seeds),
            "features": list(model.features),
        }
        provenance = {
            "gyre": code_version(),
            "experiment": {"id": self._id, "seed": self._seed},
            "inputs": inputs,
            "transitions": self._transitions,
        }
        with self._sessions.begin() as session:
            experiment = session.get(ExperimentRow, self._id)
            assert experiment is not None, f"experiment {self._id} is stored"
            stored = ModelRow.of_fit(model, inputs, [], [experiment.rig], provenance)
            session.add(stored)
            session.flush()
            policy = model_policy(stored)
            policy.rig = experiment.rig
            policy.label = f"experiment {self._id}, α = {alpha:g}: {policy.label}"
            session.add(policy)
            session.flush()
            at = ALPHAS.index(alpha)
            experiment.model_ids = _set(experiment.model_ids, at, stored.id)
            experiment.policy_ids = _set(experiment.policy_ids, at, policy.id)
            experiment.results = json_safe(results)
            experiment.done = self._done

    def evaluated(self, results: dict) -> None:
        self._write(results=json_safe(results))

    def _elapsed_s(self) -> float:
        return round(time.monotonic() - self._started, 2)

    def _write(self, **values: Any) -> None:
        """Update the row: `values`, and the steps done, so that a step's findings and its count
        arrive together."""
        values["done"] = self._done
        if "stages" in values:  # a new list: the row's JSON is replaced, not mutated
            values["stages"] = [dict(stage) for stage in values["stages"]]
        with self._sessions.begin() as session:
            session.execute(
                update(ExperimentRow).where(ExperimentRow.id == self._id).values(**values)
            )
        self._written = time.monotonic()


def _set(ids: list, at: int, value: int) -> list:
    """A copy of `ids` (one per α, None until stored) with `value` at `at`."""
    padded = [*ids, *[None] * (len(ALPHAS) - len(ids))]
    padded[at] = value
    return padded

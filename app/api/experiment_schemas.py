"""Request and response bodies of /api/experiments: the paper's experiment as a server-side job."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from app.api.schemas import Int, StrictIn, UtcDatetime
from app.service.experiments import (
    MAX_SEED,
    ExperimentSize,
    ExperimentState,
    ExperimentStatus,
)


class ExperimentIn(StrictIn):
    """Which experiment: its seed and its size; nothing else (a field it does not know is 422,
    so that no one believes they changed the schedule)."""

    model_config = ConfigDict(strict=True, extra="forbid")

    seed: Int = Field(
        0, ge=0, le=MAX_SEED, description="the seed of the whole experiment (gyre reproduce --seed)"
    )
    size: ExperimentSize = Field(
        "paper",
        description='"paper": the paper\'s sizes (2 exploration runs of k = 1…10, evaluations of '
        '1000 revolutions); "quick": a smoke run (gyre reproduce --quick)',
    )


class ExperimentStageOut(BaseModel):
    name: str = Field(description='"explore", "fit", "evaluate" or "refine oracle"')
    total: int = Field(description="its steps: revolutions or runs, fits, evaluations")
    started_s: float = Field(description="seconds after the experiment began")
    ended_s: float | None = Field(None, description="null while it goes on")


class Table1Out(BaseModel):
    """Table 1 as `gyre reproduce` writes table1.md: ours beside the paper's, "…" where a step
    has not come yet."""

    columns: list[str]
    rows: list[list[str]]


class Figure3PolicyOut(BaseModel):
    """One line of Figure 3: R̄ = H̄ − αC̄ over α, from the policy's measured H̄ and C̄."""

    label: str
    alpha: float | None = Field(description="the α it was fitted for; null: exploration policy")
    h_bar: float | None
    c_bar: float | None


class ExperimentSummaryOut(BaseModel):
    """An experiment: its request, its stage and progress, Table 1 and Figure 3 so far, and at
    its end the models and policies it stored (one per α of 0, 1, 2)."""

    id: int
    rig: str
    status: ExperimentStatus
    size: ExperimentSize
    seed: int
    settings: dict[str, Any] = Field(description="its ReproduceSettings (runs, k_max, …)")
    created_at: UtcDatetime
    ended_at: UtcDatetime | None
    stage: str = Field(description="the stage it is in, or was in when it ended")
    done: int = Field(description="steps of the stage done")
    total: int = Field(description="steps of the stage")
    stages: list[ExperimentStageOut]
    error: str | None = Field(description="why it failed or was cancelled")
    model_ids: list[int | None] = Field(description="per α (0, 1, 2): its stored model")
    policy_ids: list[int | None] = Field(description="per α: the policy made of that model")
    table1: Table1Out
    figure3: list[Figure3PolicyOut]

    @classmethod
    def fields_of(cls, state: ExperimentState) -> dict[str, Any]:
        return {
            name: getattr(state, name) for name in cls.model_fields if name not in ("table1",)
        } | {
            "table1": Table1Out(columns=list(state.table1_columns), rows=state.table1_rows),
            "figure3": [
                Figure3PolicyOut.model_validate(line, from_attributes=True)
                for line in state.figure3
            ],
        }

    @classmethod
    def of(cls, state: ExperimentState) -> ExperimentSummaryOut:
        return cls.model_validate(cls.fields_of(state))


class ExperimentOut(ExperimentSummaryOut):
    results: dict[str, Any] = Field(
        description="results.json of gyre reproduce so far (a row's keys appear as they become "
        "known), without each α's seed models: those are its stored model's"
    )

    @classmethod
    def of(cls, state: ExperimentState) -> ExperimentOut:
        results = dict(state.results)
        if "alphas" in results:
            results["alphas"] = [
                {key: value for key, value in row.items() if key != "models"}
                for row in results["alphas"]
            ]
        return cls.model_validate(cls.fields_of(state) | {"results": results})

"""Starting runs: the stored run and the loop's program of an exploration, an evaluation or
control, built here so that no route builds a row."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from sqlalchemy.orm import Session

from app.control.programs import Mode, PolicyProgram, ScheduleProgram
from app.service.errors import Conflict, NotFound
from app.service.rig_service import RigService, RunState, StateOf
from app.storage.models import Run
from app.storage.run_deletion import RunNotFound, RunStillRunning, delete_run
from app.storage.video_files import remove_files

if TYPE_CHECKING:  # app.service.policies imports this module
    from app.service.policies import PolicySpec


def control_run(policy: PolicySpec) -> tuple[Run, PolicyProgram, StateOf | None]:
    """The stored run, the loop's program and the state labelling of controlling with a policy."""
    program = PolicyProgram(policy.rule, label=policy.label, mode=Mode.CONTROL)
    run = Run(
        kind="control", status="running", params={"policy": policy.label}, policy_id=policy.id
    )
    return run, program, policy.state_of


def start_exploration(
    session: Session, rig: RigService, schedule: str, params: dict[str, Any], actions: list[str]
) -> RunState:
    """Explore with the schedule's actions; `params` are the request, kept on the run."""
    run = Run(
        kind="exploration",
        status="running",
        schedule=schedule,
        params=params,
        revolutions_planned=len(actions),
    )
    return rig.start_run(session, run, ScheduleProgram(actions, label=schedule))


def start_evaluation(
    session: Session, rig: RigService, policy: PolicySpec, revolutions: int, alpha: float
) -> RunState:
    """Run the policy for `revolutions` revolutions, scoring them with R = H̄ − α·C."""
    program = PolicyProgram(policy.rule, revolutions, label=policy.label, mode=Mode.EVALUATION)
    run = Run(
        kind="evaluation",
        status="running",
        params={"revolutions": revolutions, "policy": policy.label},
        policy_id=policy.id,
        alpha=alpha,
        revolutions_planned=revolutions,
    )
    return rig.start_run(session, run, program, policy.state_of)


def start_control(session: Session, rig: RigService, policy: PolicySpec) -> RunState:
    return rig.start_run(session, *control_run(policy))


def control_policy_id(rig: RigService, policy_id: int | None) -> int:
    """The policy a control run asks for, else the rig's active one; Conflict if neither."""
    if policy_id is not None:
        return policy_id
    if rig.active_policy_id is None:
        # The request is valid; the rig's state (no active policy) is what refuses it.
        raise Conflict("policy_id: no policy is active; give one or activate one")
    return rig.active_policy_id


def remove_run(session: Session, run_id: int, video_dir: Path) -> None:
    """Delete a run that is not running, with its rows and video (app.storage.run_deletion);
    NotFound, or Conflict while it runs. The video file goes once the rows are gone."""
    try:
        files = delete_run(session, run_id, video_dir)
    except RunNotFound as error:
        raise NotFound(str(error)) from None
    except RunStillRunning as error:
        raise Conflict(str(error)) from None
    session.commit()
    remove_files(files)

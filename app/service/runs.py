"""Starting and deleting runs: the stored run and the loop's program of an exploration, an
evaluation or control, and an exploration's schedule, built here so that no route builds a row
or a schedule."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from sqlalchemy.orm import Session

from app.control.programs import ACTION_NAMES, Mode, PolicyProgram, ScheduleProgram
from app.control.schedules import paper_schedule, parse_plan, random_schedule
from app.service.errors import Conflict, Invalid, NotFound
from app.service.live_run import StateOf
from app.service.policy_spec import PolicySpec, own_policy
from app.service.rig_service import RigService
from app.service.run_state import RunState
from app.storage import run_deletion
from app.storage.models import Run
from app.storage.video_files import remove_files

# The request field a schedule that cannot be built is about.
SCHEDULE_FIELD = {"paper": "runs", "plan": "plan", "random": "revolutions"}


def exploration_actions(params: dict[str, Any]) -> list[str]:
    """The actions of an exploration request (its `schedule` and that schedule's fields); one
    too long (MAX_REVOLUTIONS) is refused before it is built, Invalid naming the field."""
    schedule = params["schedule"]
    try:
        if schedule == "paper":
            runs = paper_schedule(params["runs"], params["k_min"], params["k_max"])
            return [action for run in runs for action in run]
        if schedule == "plan":
            return parse_plan(params["plan"], ACTION_NAMES)
        return random_schedule(params["revolutions"], params["p_a1"], params["seed"])
    except ValueError as error:
        raise Invalid(SCHEDULE_FIELD[schedule], str(error)) from None


def control_run(policy: PolicySpec) -> tuple[Run, PolicyProgram, StateOf | None]:
    """The stored run, the loop's program and the state labelling of controlling with a policy."""
    program = PolicyProgram(policy.rule, label=policy.label, mode=Mode.CONTROL)
    run = Run(
        kind="control", status="running", params={"policy": policy.label}, policy_id=policy.id
    )
    return run, program, policy.state_of


def start_exploration(session: Session, rig: RigService, params: dict[str, Any]) -> RunState:
    """Explore with the schedule of the request `params`, which are kept on the run."""
    actions = exploration_actions(params)
    schedule = params["schedule"]
    run = Run(
        kind="exploration",
        status="running",
        schedule=schedule,
        params=params,
        revolutions_planned=len(actions),
    )
    return rig.start_run(session, run, ScheduleProgram(actions, label=schedule))


def start_evaluation(
    session: Session, rig: RigService, policy_id: int, revolutions: int, alpha: float
) -> RunState:
    """Run this rig's policy for `revolutions` revolutions, scoring them with R = H̄ − α·C."""
    policy = own_policy(session, rig, policy_id)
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


def start_control(session: Session, rig: RigService, policy_id: int | None) -> RunState:
    """Control with this rig's policy, or with its active one when `policy_id` is None."""
    policy = own_policy(session, rig, control_policy_id(rig, policy_id))
    return rig.start_run(session, *control_run(policy))


def control_policy_id(rig: RigService, policy_id: int | None) -> int:
    """The policy a control run asks for, else the rig's active one; Conflict if neither."""
    if policy_id is not None:
        return policy_id
    if rig.active_policy_id is None:
        # The request is valid; the rig's state (no active policy) is what refuses it.
        raise Conflict("policy_id: no policy is active; give one or activate one")
    return rig.active_policy_id


def delete_run(session: Session, run_id: int, video_dir: Path) -> None:
    """Delete a run that is not running, with its transitions, frames and video; the models
    fitted on it stay, their `run_ids` naming it (app.storage.run_deletion). NotFound, or
    Conflict while it runs or its video is being written. The video file goes once the rows are
    gone."""
    try:
        files = run_deletion.delete_run(session, run_id, video_dir)
    except run_deletion.RunNotFound as error:
        raise NotFound(str(error)) from None
    except run_deletion.RunStillRunning as error:
        raise Conflict(str(error)) from None
    session.commit()
    remove_files(files)

"""One simulated rig: the one `make run` serves is the one `reproduce` and the CLI experiment on."""

import math
from pathlib import Path

import numpy as np
import pytest
from sqlalchemy.orm import sessionmaker

from app.config import Settings
from app.control.programs import Mode, ScheduleProgram
from app.control.schedules import parse_plan
from app.experiments.runs import evaluate
from app.rig.config import RigConfig, load_rig_config
from app.rig.simulate import SETTLE_REVOLUTIONS, Recording, sim_session
from app.service.rig_choice import rig_config
from app.service.rig_service import RigService

EXAMPLES = Path(__file__).parents[2] / "examples"
PLAN = parse_plan("a1*12,a0*4,a1*3", ("a0", "a1"))


@pytest.fixture
def served(monkeypatch) -> RigService:
    """The server's rig as `make run` (`gyre serve`, no GYRE_ variables) builds it, but with the
    simulation unpaced: speed only sets how long the clock sleeps between ticks."""
    for name in ("GYRE_RIG", "GYRE_SEED", "GYRE_LOOP_PERIOD_S", "GYRE_SIM_SPEED"):
        monkeypatch.delenv(name, raising=False)
    assert rig_config(Settings()) == rig_config(Settings(sim_speed=math.inf))
    settings = Settings(sim_speed=math.inf)
    service = RigService(settings, rig_config(settings), sessionmaker(), lambda message: None)
    yield service
    service.rig.close()


def test_the_served_rig_has_the_experiments_parameters(served):
    assert rig_config(served.settings) == RigConfig() == load_rig_config(EXAMPLES / "rig-sim.toml")
    experiment = sim_session().rig
    served_rig = served.rig
    assert served_rig.sim.pinhole == experiment.sim.pinhole
    assert served_rig.sim.pinhole.focal_px == pytest.approx(163.0)  # the calibrated one
    assert served_rig.sim.world.params == experiment.sim.world.params
    assert served_rig.actions == experiment.actions
    assert served_rig.thresholds == experiment.thresholds
    assert served_rig.clock.period_s == experiment.clock.period_s == pytest.approx(0.09)


def test_the_served_rig_sees_the_same_h_as_the_experiments(served):
    """Frame by frame, the server's loop and `evaluate` (reproduce's runs) measure the same H."""
    loop = served.loop
    loop.run_revolutions(SETTLE_REVOLUTIONS)
    recording = Recording()
    loop.subscribe(recording)
    loop.start_program(ScheduleProgram(PLAN, label="plan", mode=Mode.EVALUATION))
    loop.run_until_idle()
    served_h = [f.detection.h_px for f in recording.frames]

    experiment = evaluate(PLAN, revolutions=len(PLAN), seed=0, keep_frames=8 * len(PLAN))
    assert len(served_h) == 8 * len(PLAN)
    assert np.max(served_h) > 20  # the plan swung the ball up: the traces are not both at rest
    np.testing.assert_array_equal(np.array(served_h, dtype=float), experiment.frame_h)

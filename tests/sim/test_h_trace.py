"""The simulator measures the same H, frame by frame, as the reference recorded before speed work.

The reference (tests/sim/fixtures/h_trace_seed0.json) comes from `record_h_trace.py` run on the code
before the simulator, renderer and vision were made faster; physics, camera and vision together
must still give each frame's H within 0.5 px, and fail to detect the same frames.
"""

import json
from pathlib import Path

import numpy as np

from app.commands.sim import recording_json
from app.control.programs import ScheduleProgram
from app.control.schedules import parse_plan
from app.rig.simulate import sim_session

REFERENCE = Path(__file__).parent / "fixtures" / "h_trace_seed0.json"
TOLERANCE_PX = 0.5


def test_h_trace_matches_the_reference_within_half_a_pixel_per_frame():
    reference = json.loads(REFERENCE.read_text())
    session = sim_session(seed=reference["seed"])
    session.run(ScheduleProgram(parse_plan(reference["plan"], ("a0", "a1"))))
    measured = [frame["h"] for frame in recording_json(session.recording)["frames"]]
    expected = reference["h_px"]
    assert len(measured) == len(expected)
    assert [h is None for h in measured] == [h is None for h in expected]
    pairs = [(m, e) for m, e in zip(measured, expected, strict=True) if e is not None]
    errors = np.abs(np.array(pairs)[:, 0] - np.array(pairs)[:, 1])
    assert errors.max() <= TOLERANCE_PX, (
        f"frame {int(errors.argmax())} off by {errors.max():.3f} px"
    )

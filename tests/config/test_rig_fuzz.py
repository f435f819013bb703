"""Generated rig files at the loader: each is refused in one line naming its key, or it runs.

What it guards: a value that passes the loader and then kills, stalls or spins the loop (a
period of inf, amplitudes of 1e9, a NaN), a misspelt key taken for a default, and a refusal
that is a traceback instead of a line.
"""

import math
import re
from pathlib import Path

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from app.control.events import ProgramStatus
from app.control.programs import Mode, ScheduleProgram
from app.rig.config import RigConfigError, load_rig_config, open_rig
from app.rig.simulate import Recording, rig_loop
from tests.waiting import wait_until

# Anything a TOML file can hold where a number belongs, the non-finite and the huge included.
WILD = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
    st.sampled_from([math.inf, -math.inf, math.nan, 1e300, 1e-12, 0, -1, 1e21]),
    st.text(st.characters(exclude_categories=("Cs",)), max_size=5),
    st.booleans(),
)


def number(low: float, high: float) -> st.SearchStrategy:
    """A value in the range a rig may use (five times in six), or anything."""
    return st.one_of(*[st.floats(low, high)] * 5, WILD)


def integer(low: int, high: int) -> st.SearchStrategy:
    return st.one_of(*[st.integers(low, high)] * 5, WILD)


def pair(values: st.SearchStrategy) -> st.SearchStrategy:
    """Two values (three times in four), or a list of another length."""
    two = st.lists(values, min_size=2, max_size=2)
    return st.one_of(two, two, two, st.lists(values, max_size=3))


# Cheap valid ranges: an accepted file runs a revolution of the simulated rig in the test.
KEYS: dict[str, dict[str, st.SearchStrategy]] = {
    "sim": {
        "seed": integer(0, 1000),
        "width_px": integer(16, 320),
        "height_px": integer(16, 240),
        "focal_px": number(50, 400),
    },
    "loop": {"period_s": number(0.01, 0.2)},
    "settle": {
        "rest_h_bar_px": number(0.5, 20),
        "revolutions": integer(1, 5),
        "max_revolutions": integer(0, 50),
    },
    "actions": {
        "a1_amplitudes_notches": pair(number(0, 20)),
        "frames_per_revolution": integer(3, 16),
        "a1_cost": number(0, 10),
        "center_notches": pair(integer(90, 160)),
    },
    "vision": {
        "min_brightness": integer(0, 255),
        "ball_margin": integer(1, 255),
        "max_ball_blue": integer(0, 255),
        "patch_margin": integer(1, 255),
        "min_blob_px": integer(1, 100),
    },
}
# The drivers' sections are checked in a simulated rig's file too (a sim rig does not open them).
PORTS = st.sampled_from(
    ["/dev/ttyUSB0", "loop://", "rfc2217://lab-pc:4000", "socket://lab-pc:80", "spy://loop://"]
)
DRIVERS: dict[str, dict[str, st.SearchStrategy]] = {
    "servo": {
        "port": st.one_of(PORTS, WILD),
        "allow_port_url": st.one_of(st.booleans(), WILD),
        "baud": st.one_of(st.sampled_from([2400, 9600, 115200]), WILD),
        "channels": pair(integer(0, 5)),
        "lower_notches": pair(integer(0, 100)),
        "upper_notches": pair(integer(160, 254)),
        "read_timeout_s": number(0.01, 1.0),
        "estop": st.sampled_from(["hold", "release", "limp"]),
    },
    "camera": {
        "source": st.one_of(integer(0, 3), st.just("/dev/video0")),
        "width_px": integer(16, 4096),
        "fps": number(1, 240),
        "frame_timeout_s": number(0.1, 10),
        "exposure_raw": number(-13, 10000),
    },
}
MISSPELLINGS = ["min_brightnes", "period", "seeed", "a1_amplitude_notches"]


@st.composite
def rig_files(draw) -> dict[str, dict]:
    """Some sections, each with some of its keys, now and then a key that does not exist."""
    sections = draw(st.lists(st.sampled_from(sorted(KEYS | DRIVERS)), unique=True, max_size=5))
    document: dict[str, dict] = {}
    for section in sections:
        keys = (KEYS | DRIVERS)[section]
        names = draw(st.lists(st.sampled_from(sorted(keys)), unique=True, max_size=3))
        document[section] = {name: draw(keys[name]) for name in names}
        if section == "servo":
            document[section]["protocol"] = draw(st.sampled_from(["minissc", "maestro"]))
            document[section].setdefault("port", "/dev/ttyUSB0")
        if draw(st.integers(0, 9)) == 0:
            document[section][draw(st.sampled_from(MISSPELLINGS))] = 1
    return document


def toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return (
            "nan"
            if math.isnan(value)
            else {math.inf: "inf", -math.inf: "-inf"}.get(value, repr(value))
        )
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return '"' + "".join(c if c.isalnum() else f"\\U{ord(c):08x}" for c in value) + '"'
    return "[" + ", ".join(map(toml_value, value)) + "]"


def toml(document: dict[str, dict]) -> str:
    return "".join(
        f"[{section}]\n" + "".join(f"{k} = {toml_value(v)}\n" for k, v in keys.items())
        for section, keys in document.items()
    )


@pytest.mark.timeout(600)
@settings(
    max_examples=100,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(document=rig_files())
def test_a_generated_rig_file_is_refused_in_one_line_naming_its_key_or_runs(
    tmp_path: Path, document
):
    path = tmp_path / "rig.toml"
    path.write_text(toml(document))
    try:
        config = load_rig_config(path)
    except RigConfigError as refused:
        message = str(refused)
        assert "\n" not in message and message.startswith(f"{path}: ")
        for problem in re.split(r"; (?=[a-z0-9_.]+: )", message.removeprefix(f"{path}: ")):
            key = problem.split(": ", 1)[0]
            assert key.split(".")[0] in document, (key, document)
        event("refused")
        return
    event("runs")
    assert not any(name in MISSPELLINGS for keys in document.values() for name in keys)
    rig = open_rig(config, sim_speed=math.inf)
    loop = rig_loop(rig)
    recording = Recording()
    loop.subscribe(recording)
    program = ScheduleProgram(["a1", "a0"], label="one of each")
    loop.start_program(program)
    loop.start()
    try:
        wait_until(
            lambda: (loop.mode, recording.endings),
            lambda state: state[0] is Mode.ESTOP or bool(state[1]),
            "the program's end",
        )
        assert loop.mode is Mode.IDLE, loop.estop_reason
        assert [(e.status, e.revolutions) for e in recording.endings] == [
            (ProgramStatus.COMPLETED, 2)
        ]
        assert rig.servo.clamped_count == 0  # a1 lies within the joint limits
        assert not loop.faults and loop._thread is not None and loop._thread.is_alive()
    finally:
        loop.close()
        rig.close()

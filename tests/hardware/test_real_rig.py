"""The server on a real rig: a servo emulator on a pty and a replay of the simulated camera.

The same RigService and ControlLoop as the simulator, with the Mini SSC or Maestro driver, the
OpenCV camera and a wall clock, all from a rig TOML file.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from app.config import Settings
from app.control.actions import Ellipse
from app.main import create_app
from tests.api.utils import (
    TEST_ACCESS,
    operator_client,
    wait_for_mode,
    wait_for_revolutions,
    wait_for_run,
)
from tests.hardware.conftest import SimVideo
from tests.hardware.servo_emulator import Move, ServoEmulator
from tests.waiting import wait_until

PERIOD_S = 0.03  # a wall clock like the rig's 90 ms, only faster so the test is short
# a1 reaches 147 on joint 1, its upper limit: a rig file whose a1 passes a limit is refused.
LOWER_NOTCHES, UPPER_NOTCHES = (100, 90), (147, 160)
PACKET_BYTES = {"minissc": 6, "maestro": 8}
GET_ERRORS = bytes((0xA1,))


def write_rig_file(path: Path, protocol: str, port: Path, video: Path, estop: str = "hold") -> Path:
    path.write_text(
        f"""kind = "real"
name = "bench-{protocol}"

[servo]
protocol = "{protocol}"
port = "{port}"
estop = "{estop}"
channels = [0, 1]
lower_notches = {list(LOWER_NOTCHES)}
upper_notches = {list(UPPER_NOTCHES)}

[camera]
source = "{video}"
replay = "on_demand"

[loop]
period_s = {PERIOD_S}
"""
    )
    return path


@pytest.fixture(params=["minissc", "maestro"])
def protocol(request: pytest.FixtureRequest) -> str:
    return request.param


@pytest.fixture
def client(
    tmp_path: Path, protocol: str, emulator: ServoEmulator, sim_video: SimVideo
) -> Iterator[TestClient]:
    rig_file = write_rig_file(tmp_path / "rig.toml", protocol, emulator.link_path, sim_video.path)
    settings = Settings(
        rig=str(rig_file),
        db_url=f"sqlite:///{tmp_path / 'gyre.db'}",
        frontend_dir=tmp_path / "no-frontend",
        fit_warm_up=False,  # no fits here: no worker process competing with the drivers
        **TEST_ACCESS,
    )
    with operator_client(create_app(settings)) as client:
        yield client


def encode(protocol: str, targets: tuple[int, int]) -> bytes:
    """The bytes a controller must receive for one move of both joints (channels 0 and 1)."""
    if protocol == "minissc":
        return bytes((0xFF, 0, targets[0], 0xFF, 1, targets[1]))
    packet = b""
    for channel, notch in enumerate(targets):
        quarter_us = round(4 * (1500 + (notch - 127) * 2000 / 254))
        packet += bytes((0x84, channel, quarter_us & 0x7F, quarter_us >> 7))
    return packet


def decode(protocol: str, packet: bytes) -> tuple[int, int]:
    if protocol == "minissc":
        return packet[2], packet[5]
    notches = [
        round((value / 4 - 1500) * 254 / 2000) + 127
        for value in (packet[2] | packet[3] << 7, packet[6] | packet[7] << 7)
    ]
    return notches[0], notches[1]


def received_targets(emulator: ServoEmulator, protocol: str) -> list[tuple[int, int]]:
    """Every move the emulator received, each checked to be exactly the bytes of its targets."""
    size = PACKET_BYTES[protocol]
    received = emulator.wait_for_bytes(0)
    if protocol == "maestro" and received[:1] == GET_ERRORS:
        received = received[1:]  # a reset asked for the Maestro's errors first
    received = received[: len(received) - len(received) % size]
    targets = []
    for start in range(0, len(received), size):
        packet = received[start : start + size]
        targets.append(decode(protocol, packet))
        assert packet == encode(protocol, targets[-1]), packet.hex(" ")
    return targets


def clamp(targets: tuple[int, int]) -> tuple[int, int]:
    return (
        min(max(targets[0], LOWER_NOTCHES[0]), UPPER_NOTCHES[0]),
        min(max(targets[1], LOWER_NOTCHES[1]), UPPER_NOTCHES[1]),
    )


def contains_run(sequence: list, run: list) -> bool:
    return any(sequence[i : i + len(run)] == run for i in range(len(sequence) - len(run) + 1))


def test_an_exploration_sends_exact_bytes_within_limits_and_records_transitions(
    client: TestClient, emulator: ServoEmulator, protocol: str
) -> None:
    response = client.post("/api/runs/exploration", json={"schedule": "plan", "plan": "a1*2,a0"})
    assert response.status_code == 201, response.text
    run = wait_for_run(client, response.json()["id"])
    assert run["status"] == "completed" and run["revolutions_done"] == 3

    transitions = client.get(f"/api/runs/{run['id']}/transitions").json()["items"]
    assert [t["action"] for t in transitions] == ["a1", "a1", "a0"]
    assert [t["index"] for t in transitions] == [0, 1, 2]
    assert all(t["valid"] and t["h_bar"] > 0 for t in transitions)
    assert transitions[1]["start_h_bar"] == transitions[0]["h_bar"]

    ellipse = [clamp(point) for point in Ellipse().schedule((127, 127))]
    planned = ellipse * 2 + [ellipse[-1]] * 8
    frames = client.get(f"/api/runs/{run['id']}/frames").json()
    recorded = [tuple(frame["targets"]) for frame in frames["items"]]
    assert recorded == planned and max(t[0] for t in recorded) == UPPER_NOTCHES[0]

    sent = received_targets(emulator, protocol)
    assert contains_run(sent, planned)
    assert all(clamp(targets) == targets for targets in sent)
    rig = client.get("/api/rig").json()
    assert rig["stats"]["clamped_targets"] == 0
    # The camera driver's health is on the status: a replayed video has a newest frame.
    assert rig["camera"]["frame_age_s"] >= 0 and rig["camera"]["dropped_frames"] >= 0


def test_an_unplugged_port_estops_and_reset_reconnects_once_it_is_back(
    client: TestClient, emulator: ServoEmulator, protocol: str
) -> None:
    run = client.post("/api/runs/exploration", json={"schedule": "plan", "plan": "a1*500"}).json()
    wait_for_revolutions(client, run["id"], 1)
    emulator.unplug()

    rig = wait_for_mode(client, "estop")
    assert "servo fault" in rig["estop_reason"] and "ttyGYRE" in rig["estop_reason"]
    assert rig["faults"] == [rig["estop_reason"]]
    failed = wait_for_run(client, run["id"])
    assert failed["status"] == "failed" and failed["reason"] == rig["estop_reason"]
    assert len(client.get(f"/api/runs/{run['id']}/transitions").json()["items"]) >= 1
    assert client.get("/api/vision/mask.png").status_code == 200

    refused = client.post("/api/rig/reset")
    assert refused.status_code == 409
    assert "cannot open servo port" in refused.json()["detail"]
    assert "ttyGYRE" in refused.json()["detail"]
    assert client.get("/api/rig").json()["mode"] == "estop"

    emulator.received.clear()
    emulator.error_bits = 1 << 5  # a Maestro latches "serial timeout"; a Mini SSC keeps nothing
    emulator.plug_in()
    rig = client.post("/api/rig/reset").json()
    assert rig["mode"] == "idle" and rig["estop_reason"] is None, rig["estop_reason"]
    latched = [fault for fault in rig["faults"] if fault.startswith("Maestro error")]
    assert latched == (["Maestro error: serial timeout"] if protocol == "maestro" else [])
    emulator.wait_for_bytes(3 * PACKET_BYTES[protocol])  # the loop commands the servos again
    assert all(clamp(targets) == targets for targets in received_targets(emulator, protocol))
    again = client.post("/api/runs/exploration", json={"schedule": "plan", "plan": "a1"}).json()
    assert wait_for_run(client, again["id"])["status"] == "completed"


def test_a_port_unplugged_at_start_up_starts_the_server_in_estop_until_it_is_back(
    tmp_path: Path, emulator: ServoEmulator, sim_video: SimVideo
) -> None:
    emulator.unplug()
    rig_file = write_rig_file(tmp_path / "rig.toml", "minissc", emulator.link_path, sim_video.path)
    settings = Settings(
        rig=str(rig_file),
        db_url=f"sqlite:///{tmp_path / 'gyre.db'}",
        frontend_dir=tmp_path / "no-frontend",
        fit_warm_up=False,  # no fits here: no worker process competing with the drivers
        **TEST_ACCESS,
    )
    with operator_client(create_app(settings)) as client:
        rig = client.get("/api/rig").json()
        assert rig["mode"] == "estop"
        assert rig["estop_reason"].startswith("driver fault at start-up: cannot open servo port")
        assert "ttyGYRE" in rig["estop_reason"]
        refused = client.post("/api/runs/exploration", json={"schedule": "plan", "plan": "a1"})
        assert refused.status_code == 409 and "e-stop" in refused.json()["detail"]
        assert client.get("/api/runs").json()["items"] == []
        assert client.post("/api/rig/reset").status_code == 409

        emulator.plug_in()
        assert client.post("/api/rig/reset").json()["mode"] == "idle"
        run = client.post("/api/runs/exploration", json={"schedule": "plan", "plan": "a1"}).json()
        assert wait_for_run(client, run["id"])["status"] == "completed"
        assert all(clamp(targets) == targets for targets in received_targets(emulator, "minissc"))


@pytest.mark.parametrize(
    ("protocol", "estop"), [("minissc", "hold"), ("maestro", "hold"), ("maestro", "release")]
)
def test_estop_holds_the_last_target_or_releases_the_maestro_until_reset(
    tmp_path: Path, emulator: ServoEmulator, sim_video: SimVideo, protocol: str, estop: str
) -> None:
    rig_file = write_rig_file(
        tmp_path / "rig.toml", protocol, emulator.link_path, sim_video.path, estop
    )
    settings = Settings(
        rig=str(rig_file),
        db_url=f"sqlite:///{tmp_path / 'gyre.db'}",
        frontend_dir=tmp_path / "no-frontend",
        fit_warm_up=False,
        **TEST_ACCESS,
    )
    with operator_client(create_app(settings)) as client:
        run = client.post("/api/runs/exploration", json={"schedule": "plan", "plan": "a1*500"})
        wait_for_revolutions(client, run.json()["id"], 1)
        assert client.post("/api/rig/estop").json()["mode"] == "estop"
        emulator.wait_until_drained()  # what the loop sent up to the e-stop
        moves = len(emulator.moves)
        loop = client.app.state.rig.loop
        ticks = loop.ticks
        wait_until(lambda: loop.ticks >= ticks + 10, what="10 ticks in e-stop")
        emulator.wait_until_drained()
        assert len(emulator.moves) == moves  # nothing is commanded during an e-stop
        last = emulator.moves[-2:]
        if estop == "release":
            assert last == [Move("target", 0, 0), Move("target", 1, 0)]  # pulses off
        else:
            assert [move.channel for move in last] == [0, 1]
            assert all(move.value > 0 for move in last)  # still driving the last target
        assert client.get("/api/rig").json()["faults"] == ["emergency stop"]

        emulator.received.clear()
        assert client.post("/api/rig/reset").json()["mode"] == "idle"
        emulator.wait_for_bytes(3 * PACKET_BYTES[protocol])  # driving the servos again
        assert all(clamp(targets) == targets for targets in received_targets(emulator, protocol))


def test_the_status_says_whether_the_servo_controller_answered(
    client: TestClient, protocol: str
) -> None:
    """A Maestro answers Get Errors at open; a Mini SSC never answers: unverified."""
    rig = client.get("/api/rig").json()
    assert rig["mode"] == "idle" and rig["faults"] == []
    assert rig["stats"]["servo_verified"] is (protocol == "maestro")


def test_a_silent_maestro_port_is_a_named_fault_at_start(
    tmp_path: Path, emulator: ServoEmulator, sim_video: SimVideo
) -> None:
    """A pseudo-terminal where no Maestro listens: the server starts in e-stop saying so,
    where it was idle with no fault while every command went nowhere."""
    emulator.answers_queries = False
    rig_file = write_rig_file(tmp_path / "rig.toml", "maestro", emulator.link_path, sim_video.path)
    settings = Settings(
        rig=str(rig_file),
        db_url=f"sqlite:///{tmp_path / 'gyre.db'}",
        frontend_dir=tmp_path / "no-frontend",
        fit_warm_up=False,
        **TEST_ACCESS,
    )
    with operator_client(create_app(settings)) as client:
        rig = client.get("/api/rig").json()
        assert rig["mode"] == "estop"
        assert rig["estop_reason"].startswith(
            "driver fault at start-up: no Maestro answers Get Errors: servo port "
        )
        assert "ttyGYRE" in rig["estop_reason"] and "no reply" in rig["estop_reason"]
        refused = client.post("/api/runs/exploration", json={"schedule": "plan", "plan": "a1"})
        assert refused.status_code == 409
        emulator.answers_queries = True
        assert client.post("/api/rig/reset").json()["mode"] == "idle"


def test_a_release_the_unplugged_port_kept_from_the_maestro_is_sent_once_it_is_back(
    tmp_path: Path, emulator: ServoEmulator, sim_video: SimVideo
) -> None:
    rig_file = write_rig_file(
        tmp_path / "rig.toml", "maestro", emulator.link_path, sim_video.path, "release"
    )
    settings = Settings(
        rig=str(rig_file),
        db_url=f"sqlite:///{tmp_path / 'gyre.db'}",
        frontend_dir=tmp_path / "no-frontend",
        fit_warm_up=False,
        **TEST_ACCESS,
    )
    with operator_client(create_app(settings)) as client:
        run = client.post("/api/runs/exploration", json={"schedule": "plan", "plan": "a1*500"})
        wait_for_revolutions(client, run.json()["id"], 1)
        emulator.unplug()
        rig = wait_for_mode(client, "estop")
        assert any(fault.startswith("servo release failed") for fault in rig["faults"])

        emulator.received.clear()
        emulator.plug_in()
        assert client.post("/api/rig/reset").json()["mode"] == "idle"
        release = bytes.fromhex("84 00 00 00 84 01 00 00")
        received = emulator.wait_for_bytes(len(GET_ERRORS + release) + PACKET_BYTES["maestro"])
        assert received.startswith(GET_ERRORS + release)  # before any target


def test_the_errors_a_maestro_latched_before_the_start_are_on_the_status(
    tmp_path: Path, emulator: ServoEmulator, sim_video: SimVideo
) -> None:
    emulator.error_bits = 1 << 0  # "serial signal": a baud-rate mismatch, or noise on the line
    rig_file = write_rig_file(tmp_path / "rig.toml", "maestro", emulator.link_path, sim_video.path)
    settings = Settings(
        rig=str(rig_file),
        db_url=f"sqlite:///{tmp_path / 'gyre.db'}",
        frontend_dir=tmp_path / "no-frontend",
        fit_warm_up=False,
        **TEST_ACCESS,
    )
    with operator_client(create_app(settings)) as client:
        rig = client.get("/api/rig").json()
        assert rig["mode"] == "idle" and rig["faults"] == ["Maestro error: serial signal"]

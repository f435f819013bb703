"""Servo drivers against an emulated controller: exact bytes, clamping, unplug and reconnect."""

from __future__ import annotations

import pytest
from pydantic import ValidationError
from serial.serialposix import Serial as PosixSerial

from hardware.interfaces import DriverFault
from hardware.servo import Maestro, MaestroConfig, MiniSSC, MiniSSCConfig
from tests.hardware.rfc2217_server import RFC2217Server
from tests.hardware.servo_emulator import Move, ServoEmulator
from tests.waiting import wait_until

FULL_RANGE = {"lower_notches": (0, 0), "upper_notches": (254, 254)}
GET_ERRORS = "a1 "  # what a Maestro is asked first at every open


def test_minissc_sends_notches_unchanged(emulator: ServoEmulator) -> None:
    bus = MiniSSC(MiniSSCConfig(port=str(emulator.link_path), **FULL_RANGE))
    bus.write((127, 200))
    bus.write((0, 254))
    bus.close()
    expected = bytes.fromhex("ff 00 7f ff 01 c8 ff 00 00 ff 01 fe")
    assert emulator.wait_for_bytes(len(expected)) == expected
    assert bus.last_packet == bytes.fromhex("ff 00 00 ff 01 fe")


def test_minissc_channel_offset_goes_on_the_wire(emulator: ServoEmulator) -> None:
    config = MiniSSCConfig(port=str(emulator.link_path), channels=(2, 5), channel_offset=8)
    bus = MiniSSC(config)
    bus.write((127, 130))
    bus.close()
    assert emulator.wait_for_bytes(6) == bytes.fromhex("ff 0a 7f ff 0d 82")


def test_maestro_sends_quarter_microseconds(emulator: ServoEmulator) -> None:
    bus = Maestro(MaestroConfig(port=str(emulator.link_path), **FULL_RANGE))
    bus.write((127, 254))
    bus.write((0, 127))
    bus.close()
    # 1500 µs = 6000 = 0x70 + 0x2E·128; 2500 µs = 10000 = 0x10 + 0x4E·128; 500 µs = 2000.
    expected = bytes.fromhex(GET_ERRORS + "84 00 70 2e 84 01 10 4e 84 00 50 0f 84 01 70 2e")
    assert emulator.wait_for_bytes(len(expected)) == expected


def test_maestro_release_sends_target_zero_on_its_channels_then_writes_resume(
    emulator: ServoEmulator,
) -> None:
    bus = Maestro(MaestroConfig(port=str(emulator.link_path), channels=(3, 7)))
    bus.write((127, 127))
    bus.release()
    assert bus.last_targets is None
    bus.write((300, -5))  # after a reset: clamped as ever
    bus.close()
    emulator.wait_for_bytes(25)
    assert emulator.moves == [
        Move("target", 3, 6000),
        Move("target", 7, 6000),
        Move("target", 3, 0),  # 0: no pulses, the servo goes limp
        Move("target", 7, 0),
        Move("target", 3, round(4 * (1500 + 60 * 2000 / 254))),  # clamped to 187 notches
        Move("target", 7, round(4 * (1500 - 60 * 2000 / 254))),  # clamped to 67 notches
    ]


def test_the_minissc_cannot_release(emulator: ServoEmulator) -> None:
    bus = MiniSSC(MiniSSCConfig(port=str(emulator.link_path)))
    with pytest.raises(NotImplementedError, match="cannot release"):
        bus.release()
    bus.close()
    assert emulator.wait_for_bytes(0) == b""


def test_maestro_sends_speed_and_acceleration_on_open(emulator: ServoEmulator) -> None:
    config = MaestroConfig(
        port=str(emulator.link_path),
        speed_quarter_us_per_10ms=200,
        acceleration_quarter_us_per_10ms_per_80ms=10,
    )
    Maestro(config).close()
    expected = bytes.fromhex(GET_ERRORS + "87 00 48 01 87 01 48 01 89 00 0a 00 89 01 0a 00")
    assert emulator.wait_for_bytes(len(expected)) == expected


def test_maestro_names_the_errors_it_had_latched_when_opened_once(
    emulator: ServoEmulator,
) -> None:
    emulator.error_bits = 0b1_0001_0000
    bus = Maestro(MaestroConfig(port=str(emulator.link_path)))
    bus.write((100, 150))
    assert bus.controller_errors() == [
        "Maestro error: serial protocol",
        "Maestro error: script program counter",
    ]
    assert bus.controller_errors() == []
    bus.close()


@pytest.mark.parametrize("driver", ["minissc", "maestro"])
def test_targets_beyond_limits_arrive_clamped(emulator: ServoEmulator, driver: str) -> None:
    limits = {"lower_notches": (67, 90), "upper_notches": (187, 160)}
    port = str(emulator.link_path)
    bus = (
        MiniSSC(MiniSSCConfig(port=port, **limits))
        if driver == "minissc"
        else Maestro(MaestroConfig(port=port, **limits))
    )
    assert bus.write((120, 130)) == (120, 130)
    assert bus.clamped_count == 0
    assert bus.write((250, 10)) == (187, 90)
    assert bus.write((-40, 999)) == (67, 160)
    assert bus.clamped_count == 2
    bus.close()
    emulator.wait_for_bytes(len(bus.last_packet) * 3)
    values = [move.value for move in emulator.moves]
    if driver == "maestro":
        neutral, step = bus.config.neutral_us[0], bus.config.us_per_notch[0]
        values = [round((value / 4 - neutral) / step) + 127 for value in values]
    assert values == [120, 130, 187, 90, 67, 160]


def test_unplugged_port_faults_and_reconnect_recovers(emulator: ServoEmulator) -> None:
    bus = MiniSSC(MiniSSCConfig(port=str(emulator.link_path)))
    bus.write((127, 127))
    emulator.wait_for_bytes(6)
    emulator.unplug()
    with pytest.raises(DriverFault, match="ttyGYRE"):
        bus.write((130, 130))
    with pytest.raises(DriverFault, match="reconnect"):
        bus.write((130, 130))
    with pytest.raises(DriverFault, match="cannot open"):
        bus.reconnect()

    emulator.received.clear()
    emulator.moves.clear()
    emulator.plug_in()
    bus.reconnect()
    bus.write((140, 110))
    bus.close()
    assert emulator.wait_for_bytes(6) == bytes.fromhex("ff 00 8c ff 01 6e")
    assert emulator.moves == [Move("minissc", 0, 140), Move("minissc", 1, 110)]


def test_a_port_in_use_is_refused_until_its_holder_lets_it_go(emulator: ServoEmulator) -> None:
    """Two processes on one port would interleave their packets and both drive the arm."""
    holder = MiniSSC(MiniSSCConfig(port=str(emulator.link_path)))
    with pytest.raises(DriverFault, match=r"cannot open servo port .*exclusively lock"):
        MiniSSC(MiniSSCConfig(port=str(emulator.link_path)))
    second = MiniSSC(MiniSSCConfig(port=str(emulator.link_path)), connect=False)
    holder.close()
    second.reconnect()
    second.write((140, 110))
    second.close()
    assert emulator.wait_for_bytes(6) == bytes.fromhex("ff 00 8c ff 01 6e")


def test_a_device_that_stops_taking_bytes_is_a_fault_within_the_write_timeout(
    emulator: ServoEmulator, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A wedged USB adapter keeps its bytes: flush's tcdrain would wait for them for ever."""
    bus = MiniSSC(MiniSSCConfig(port=str(emulator.link_path), write_timeout_s=0.05))
    bus.write((127, 127))
    monkeypatch.setattr(PosixSerial, "out_waiting", property(lambda _port: 6))
    with pytest.raises(DriverFault, match=r"the device took no bytes for 0\.05 s"):
        bus.write((130, 130))
    monkeypatch.undo()
    bus.reconnect()
    bus.write((140, 110))
    bus.close()
    assert emulator.wait_for_bytes(18)[-6:] == bytes.fromhex("ff 00 8c ff 01 6e")


def test_a_port_shared_over_rfc2217_opens_and_carries_the_commands() -> None:
    """pyserial's RFC 2217 client refuses a write timeout: such a port could never open."""
    server = RFC2217Server()
    try:
        bus = MiniSSC(MiniSSCConfig(port=server.url, allow_port_url=True))
        bus.write((140, 110))
        bus.close()
        wait_until(lambda: bytes(server.received), lambda got: len(got) >= 6, "the packet")
        assert bytes(server.received) == bytes.fromhex("ff 00 8c ff 01 6e")
    finally:
        server.close()


def test_a_silent_port_is_no_maestro_a_fault_at_open_not_after_every_command(
    emulator: ServoEmulator,
) -> None:
    emulator.answers_queries = False
    with pytest.raises(DriverFault, match=r"no Maestro answers Get Errors.*ttyGYRE.*no reply"):
        Maestro(MaestroConfig(port=str(emulator.link_path), read_timeout_s=0.1))
    bus = Maestro(MaestroConfig(port=str(emulator.link_path)), connect=False)
    with pytest.raises(DriverFault, match="no Maestro answers"):
        bus.reconnect()
    with pytest.raises(DriverFault, match="closed"):
        bus.write((127, 127))  # the port is not left open behind the fault


def test_a_device_answering_what_no_maestro_answers_is_refused_at_open(
    emulator: ServoEmulator,
) -> None:
    emulator.error_bits = 0xFFFF  # bits 9–15 are never set by a Maestro
    with pytest.raises(DriverFault, match="answered Get Errors with ff ff: not a Maestro"):
        Maestro(MaestroConfig(port=str(emulator.link_path)))


def test_only_the_maestro_is_verified_the_minissc_never_answers(emulator: ServoEmulator) -> None:
    port = str(emulator.link_path)
    assert Maestro(MaestroConfig(port=port)).verified
    assert not MiniSSC(MiniSSCConfig(port=port)).verified


@pytest.mark.parametrize(
    "port",
    [
        "spy:///dev/ttyUSB0?file=/tmp/written",
        "socket://example.org:80",
        "hwgrep://.*",
        "ttyUSB0",
        "",
    ],
)
def test_a_port_is_a_device_path_unless_urls_are_allowed(port: str) -> None:
    with pytest.raises(ValidationError, match="port"):
        MiniSSCConfig(port=port)


@pytest.mark.parametrize(
    ("port", "allowed"),
    [
        ("loop://", True),
        ("rfc2217://lab-pc:4000", True),
        ("rfc2217://:4000", False),
        ("rfc2217://lab-pc", False),
        ("rfc2217://lab-pc:4000?logging=debug", False),
        ("loop://?logging=debug", False),
        ("socket://lab-pc:4000", False),
        ("spy://loop://?file=/tmp/written", False),
    ],
)
def test_an_opted_in_url_is_loop_or_rfc2217_naming_its_host(port: str, allowed: bool) -> None:
    if allowed:
        assert MiniSSCConfig(port=port, allow_port_url=True).port == port
    else:
        with pytest.raises(ValidationError, match="port"):
            MiniSSCConfig(port=port, allow_port_url=True)


def test_config_rejects_impossible_channels() -> None:
    with pytest.raises(ValueError, match="exceeds 254"):
        MiniSSCConfig(port="/dev/ttyUSB0", channels=(0, 250), channel_offset=8)
    with pytest.raises(ValueError, match="two channels"):
        MaestroConfig(port="/dev/ttyACM0", channels=(3, 3))
    with pytest.raises(DriverFault, match="cannot open"):
        MiniSSC(MiniSSCConfig(port="/nonexistent/ttyUSB9"))

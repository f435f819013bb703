"""Rig configuration files: the examples load, bad files are refused naming the key."""

import math
from pathlib import Path

import pytest

from app.rig.config import RigConfigError, load_rig_config, open_rig
from app.rig.simulate import rig_loop
from hardware.servo import MaestroConfig, MiniSSCConfig

EXAMPLES = Path(__file__).parents[2] / "examples"
MINISSC = '[servo]\nprotocol = "minissc"\nport = "/dev/ttyX"\n'


@pytest.mark.parametrize("name", ["rig-sim.toml", "rig-minissc.toml", "rig-maestro.toml"])
def test_the_example_rigs_load(name):
    config = load_rig_config(EXAMPLES / name)
    assert config.loop.period_s == pytest.approx(0.09)
    assert config.actions.build()["a1"].amplitudes_notches == (20, 30)


def test_the_simulated_example_opens_a_working_rig():
    rig = open_rig(load_rig_config(EXAMPLES / "rig-sim.toml"))
    assert rig.camera.read_latest().image.shape == (120, 160, 3)
    assert rig.servo.write((300, -5)) == (187, 67)


@pytest.mark.parametrize(
    ("text", "key"),
    [
        ('kind = "real"\n[camera]\nsource = 0\n', "servo"),
        ('kind = "sim"\n[loop]\nperiod_s = -1\n', "loop.period_s"),
        ("[vision]\nmin_brightness = 400\n", "vision.min_brightness"),
        ('[servo]\nprotocol = "dynamixel"\nport = "/dev/ttyX"\n', "servo.protocol"),
        (
            '[servo]\nprotocol = "minissc"\nport = "/dev/ttyX"\nlower_notches = [10, 300]\n',
            "servo.lower_notches.1",
        ),
        (
            '[servo]\nprotocol = "minissc"\nport = "/dev/ttyX"\nneutral_us = [1500, 1500]\n',
            "servo.neutral_us",
        ),
        (
            '[servo]\nprotocol = "maestro"\nport = "/dev/ttyX"\nchannels = [0, 30]\n',
            "servo.channels.1",
        ),
        ("[sim]\nseeed = 3\n", "sim.seeed"),
        ("kind = \n", "rig.toml"),
        ('[servo]\nprotocol = "maestro"\nport = "/dev/ttyX"\nestop = "limp"\n', "servo.estop"),
        ('[servo]\nprotocol = "minissc"\nport = "/dev/ttyX"\nestop = "release"\n', "servo.estop"),
    ],
)
def test_a_bad_file_is_refused_with_the_key_and_the_reason(tmp_path, text, key):
    path = tmp_path / "rig.toml"
    path.write_text(text)
    with pytest.raises(RigConfigError, match=key.replace(".", r"\.")):
        load_rig_config(path)


def test_the_servo_section_is_the_drivers_own_config():
    minissc = load_rig_config(EXAMPLES / "rig-minissc.toml").servo
    maestro = load_rig_config(EXAMPLES / "rig-maestro.toml").servo
    assert isinstance(minissc, MiniSSCConfig) and minissc.limits.upper_notches == (187, 187)
    assert isinstance(maestro, MaestroConfig)
    assert maestro.calibration[0].quarter_us(127) == 6000  # 1500 µs


def test_the_minissc_refuses_release_saying_why(tmp_path):
    path = tmp_path / "rig.toml"
    path.write_text('[servo]\nprotocol = "minissc"\nport = "/dev/ttyX"\nestop = "release"\n')
    with pytest.raises(RigConfigError, match="Mini SSC cannot release its servos"):
        load_rig_config(path)


def test_estop_holds_by_default_and_a_maestro_may_release(tmp_path):
    path = tmp_path / "rig.toml"
    path.write_text('[servo]\nprotocol = "maestro"\nport = "/dev/ttyX"\nestop = "release"\n')
    assert load_rig_config(path).servo.estop == "release"
    assert load_rig_config(EXAMPLES / "rig-minissc.toml").servo.estop == "hold"


def test_an_idle_rig_holds_its_arm_at_the_ellipses_centre(tmp_path):
    """Not at the neutral notch: on a rig whose limits exclude it, every hold was clamped, and
    the first a1 revolution jumped from a limit to the ellipse."""
    path = tmp_path / "rig.toml"
    path.write_text("[actions]\ncenter_notches = [140, 150]\n")
    rig = open_rig(load_rig_config(path), sim_speed=math.inf)
    loop = rig_loop(rig)
    loop.run_revolutions(1)
    assert rig.servo.last_targets == (140, 150) and rig.servo.clamped_count == 0

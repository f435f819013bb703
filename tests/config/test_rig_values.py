"""Rig values the hardware cannot mean are refused on load, naming the key, in one line."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from app.rig.config import RigConfig, RigConfigError, load_rig_config, open_rig
from hardware.sim.params import SimParams

ROOT = Path(__file__).parents[2]
REAL = 'kind = "real"\nname = "bench"\n[camera]\nsource = 0\n'
MAESTRO = REAL + '[servo]\nprotocol = "maestro"\nport = "/dev/ttyACM0"\n'


@pytest.mark.parametrize(
    ("text", "key"),
    [
        ("[loop]\nperiod_s = inf\n", "loop.period_s"),  # killed the loop thread
        ("[loop]\nperiod_s = 1e300\n", "loop.period_s"),  # a core at 100 %
        ("[loop]\nperiod_s = 1e-12\n", "loop.period_s"),  # a core at 100 %
        ("[loop]\nperiod_s = nan\n", "loop.period_s"),
        ("[actions]\na1_amplitudes_notches = [1e9, 1e9]\n", "actions.a1_amplitudes_notches"),
        ("[actions]\na1_amplitudes_notches = [nan, 30]\n", "actions.a1_amplitudes_notches"),
        ("[actions]\na1_amplitudes_notches = [20, 61]\n", "actions.a1_amplitudes_notches"),
        ("[actions]\nframes_per_revolution = 1e12\n", "actions.frames_per_revolution"),
        ("[actions]\na1_cost = inf\n", "actions.a1_cost"),
        ("[actions]\ncenter_notches = [200, 127]\n", "actions.center_notches"),
        ("[sim]\nwidth_px = 1000000\n", "sim.width_px"),
        ("[sim]\nfocal_px = inf\n", "sim.focal_px"),
        ("[sim]\nseed = -1\n", "sim.seed"),
        ("[sim]\nball_mass_kg = 0.04\n", "sim.ball_mass_kg"),  # calibrated once, not a key
        ("[sim]\nservo_kp_nm_per_rad = [0, 1.2]\n", "sim.servo_kp_nm_per_rad"),
        ("[sim]\nservo_kp_nm_per_rad = [2.75]\n", "sim.servo_kp_nm_per_rad"),
        ("[sim]\nservo_rotor_inertia_kgm2 = [1, 0]\n", "sim.servo_rotor_inertia_kgm2"),
        ("[sim]\nservo_rotor_inertia_kgm2 = [-1e-3, 0]\n", "sim.servo_rotor_inertia_kgm2"),
        (
            "[sim]\nlink1_bend_compliance_rad_per_nm = -0.1\n",
            "sim.link1_bend_compliance_rad_per_nm",
        ),
        # a spring faster than the 9 ms step integrates
        (
            "[sim]\nlink1_bend_compliance_rad_per_nm = 0.01\n",
            "sim.link1_bend_compliance_rad_per_nm",
        ),
        ("[sim]\nlink1_sag_compliance_rad_per_nm = 0.01\n", "sim.link1_sag_compliance_rad_per_nm"),
        ("[sim]\ncord_compliance_m_per_n = 0.001\n", "sim.cord_compliance_m_per_n"),
        ("[sim]\ncord_compliance_m_per_n = 5\n", "sim.cord_compliance_m_per_n"),
        ("[sim]\ncord_damping_ratio = nan\n", "sim.cord_damping_ratio"),
        ("[sim]\nlink1_flex_damping_ratio = 2\n", "sim.link1_flex_damping_ratio"),
        ("[sim]\nexposure_s = 0.1\n", "sim.exposure_s"),  # longer than the 90 ms frame
        ("[sim]\nexposure_s = -0.01\n", "sim.exposure_s"),
        ("[sim]\nlatency_frames = 11\n", "sim.latency_frames"),
        ("[sim]\ntimestep_s = 0.005\n", "sim.timestep_s"),  # must divide the 90 ms tick
        ("[sim]\nlatency_frames = 1.5\n", "sim.latency_frames"),
        ("[settle]\nrest_h_bar_px = nan\n", "settle.rest_h_bar_px"),
        ("[vision]\nmin_brightnes = 150\n", "vision.min_brightnes"),
        (MAESTRO.replace("source = 0", "source = 0\nfps = inf"), "camera.fps"),
        (MAESTRO.replace("source = 0", "source = 0\nwidth_px = 100000"), "camera.width_px"),
        (
            MAESTRO.replace("source = 0", "source = 0\nframe_timeout_s = 1e9"),
            "camera.frame_timeout_s",
        ),
        (MAESTRO + "baud = 1e21\n", "servo.baud"),
        (MAESTRO + "baud = 12345\n", "servo.baud"),
        (MAESTRO + "channels = [0, 0]\n", "servo.channels"),
        (MAESTRO + "read_timeout_s = inf\n", "servo.read_timeout_s"),
        (MAESTRO + "neutral_us = [nan, 1500]\n", "servo.neutral_us"),
        (MAESTRO.replace("/dev/ttyACM0", "spy:///dev/ttyACM0?file=/tmp/x"), "servo.port"),
        (
            MAESTRO.replace("/dev/ttyACM0", "socket://lab-pc:80") + "allow_port_url = true\n",
            "servo.port",
        ),
        (
            MAESTRO + "upper_notches = [150, 187]\n",  # a1 needs 127 + 20 = 147: fits
            None,
        ),
        (MAESTRO + "upper_notches = [140, 187]\n", "actions.a1_amplitudes_notches"),
        (MAESTRO.replace('name = "bench"\n', ""), "name"),
    ],
)
def test_a_value_the_rig_cannot_mean_is_refused_naming_its_key(tmp_path, text, key):
    path = tmp_path / "rig.toml"
    path.write_text(text)
    if key is None:
        assert load_rig_config(path).servo.upper_notches == (150, 187)
        return
    with pytest.raises(RigConfigError) as refused:
        load_rig_config(path)
    message = str(refused.value)
    assert message.startswith(f"{path}: ")
    assert re.search(rf"(^|: |; ){re.escape(key)}(\.\d)?: ", message), message
    assert "\n" not in message


def test_the_simulated_rig_keeps_its_name_and_the_examples_name_theirs():
    assert RigConfig().name == "sim"
    names = {
        load_rig_config(ROOT / "examples" / f"rig-{n}.toml").name for n in ("minissc", "maestro")
    }
    assert "sim" not in names and len(names) == 2


def test_a_changed_key_is_checked_as_in_a_file():
    with pytest.raises(RigConfigError, match=r"loop\.period_s: Input should be a finite number"):
        RigConfig().replace("loop", period_s=float("inf"))


@pytest.mark.timeout(60)
def test_gyre_serve_refuses_a_bad_rig_file_in_one_line_without_a_traceback(tmp_path):
    path = tmp_path / "rig.toml"
    path.write_text("[loop]\nperiod_s = inf\n[vision]\nmin_brightnes = 150\n")
    env = os.environ | {"PYTHONPATH": str(ROOT), "GYRE_DB_URL": f"sqlite:///{tmp_path}/g.db"}
    result = subprocess.run(
        [
            sys.executable,
            "-c",
            "from app.cli import main; main()",
            "serve",
            "--rig",
            str(path),
            "--port",
            "0",
        ],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        timeout=50,
    )
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [
        f"gyre serve: {path}: vision.min_brightnes: Extra inputs are not permitted; "
        "loop.period_s: Input should be a finite number"
    ]
    assert "Traceback" not in result.stdout + result.stderr


def test_a_variant_rigs_sim_keys_reach_the_simulator(tmp_path):
    path = tmp_path / "rig.toml"
    path.write_text(
        'name = "sim-variant"\n[sim]\ncord_compliance_m_per_n = 0.02\n'
        "servo_kp_nm_per_rad = [3.0, 1.35]\nlatency_frames = 1\nexposure_s = 0.027\n"
    )
    rig = open_rig(load_rig_config(path))
    world = rig.sim.world
    assert world.params.cord_compliance_m_per_n == 0.02
    assert world.params.servo_kp_nm_per_rad == (3.0, 1.35)
    assert world.model.joint("cord").type == 2  # a slide
    assert rig.sim.exposure_steps == 3 and rig.camera.captures
    assert RigConfig().sim.params() == SimParams()


def test_a_stiffer_spring_is_taken_with_a_finer_step(tmp_path):
    """A sag compliance too stiff for the 9 ms step is refused there and taken at 4.5 ms."""
    text = "[sim]\nlink1_sag_compliance_rad_per_nm = 0.023\n"
    path = tmp_path / "rig.toml"
    path.write_text(text)
    with pytest.raises(RigConfigError, match=r"sim\.link1_sag_compliance_rad_per_nm: too stiff"):
        load_rig_config(path)
    path.write_text(text + "timestep_s = 0.0045\n")
    assert load_rig_config(path).sim.params().timestep_s == 0.0045

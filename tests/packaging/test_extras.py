"""The core installs without the extras, and a command that needs one names it.

A missing extra is simulated in a subprocess by a meta-path finder that refuses its modules, as
an install without it would."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

from packaging.requirements import Requirement

from app.commands.extras import EXTRAS

REPO = Path(__file__).resolve().parents[2]
BLOCKER = """\
import sys
class Missing:
    def find_spec(self, name, path=None, target=None):
        if name.partition(".")[0] in {blocked!r}:
            raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)
sys.meta_path.insert(0, Missing())
"""


def without(modules: tuple[str, ...], code: str, cwd: Path) -> subprocess.CompletedProcess:
    script = BLOCKER.format(blocked=set(modules)) + code
    return subprocess.run([sys.executable, "-c", script], cwd=cwd, capture_output=True, text=True)


def gyre_without(modules: tuple[str, ...], *args: str, cwd: Path) -> subprocess.CompletedProcess:
    return without(modules, f"from app.cli import cli\ncli({list(args)!r})\n", cwd)


def test_each_extra_lists_the_modules_of_its_requirements() -> None:
    extras = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    extras = extras["optional-dependencies"]
    assert set(EXTRAS) == set(extras) - {"dev"}
    for extra, requirements in extras.items():
        if extra == "dev":
            continue
        modules = set()
        for requirement in map(Requirement, requirements):
            modules |= {requirement.name.replace("-", "_"), *requirement.extras}
        assert modules == set(EXTRAS[extra]), extra


def test_gyre_study_without_the_study_extra_says_which_to_install(tmp_path: Path) -> None:
    for module in EXTRAS["study"]:
        result = gyre_without((module,), "study", "--grid", "default", "--quick", cwd=tmp_path)
        assert result.returncode == 1
        assert result.stderr == "gyre study needs the study extra: pip install 'gyre[study]'\n"
    assert not any(tmp_path.iterdir())


def test_gyre_reproduce_without_the_study_extra_says_which_to_install(tmp_path: Path) -> None:
    result = gyre_without(("matplotlib",), "reproduce", "--out", "out", "--quick", cwd=tmp_path)
    assert result.returncode == 1
    assert result.stderr == "gyre reproduce needs the study extra: pip install 'gyre[study]'\n"


def test_the_environment_without_the_gym_extra_says_which_to_install(tmp_path: Path) -> None:
    result = without(("gymnasium",), "import app.envs\n", tmp_path)
    assert result.returncode == 1
    assert result.stderr.splitlines()[-1] == (
        "ModuleNotFoundError: Gyre's Gymnasium environment needs the gym extra: "
        "pip install 'gyre[gym]'"
    )


def test_the_server_and_the_core_commands_run_without_any_extra(tmp_path: Path) -> None:
    every_extra = tuple({module for modules in EXTRAS.values() for module in modules})
    serve = f"""
from fastapi.testclient import TestClient
from app.config import Settings
from app.main import create_app
from tests.api.utils import TEST_ACCESS, operator_client
settings = Settings(db_url="sqlite:///{tmp_path / "gyre.db"}", fit_warm_up=False, **TEST_ACCESS)
with operator_client(create_app(settings)) as client:
    assert client.get("/api/rig").status_code == 200
print("served")
"""
    result = without(every_extra, serve, REPO)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "served"
    fit = gyre_without(
        every_extra,
        "explore",
        "--out",
        "t.csv",
        "--runs",
        "1",
        "--k-max",
        "1",
        "--quiet",
        cwd=tmp_path,
    )
    assert fit.returncode == 0, fit.stderr

"""The contract holds under a fuzzer: Schemathesis, every check on, against a live uvicorn.

Each operation of the OpenAPI schema gets the coverage phase (boundary and invalid values of
every parameter, methods the path does not support, requests without or with a wrong token) and
generated examples, valid and invalid; then the stateful phase chains operations through the
links Schemathesis infers (a run's id into `/api/runs/{run_id}`, ...). A 500, a status the route
does not declare, a body or header off the schema, a schema-valid request refused or an invalid
one accepted fails the test. The rig is the simulated one: the runs, e-stops and resets the
fuzzer sends move nothing real.

By hand, against `gyre serve --token tok` (the exclusions below then show as failures):
    schemathesis run http://127.0.0.1:8000/openapi.json -H "Authorization: Bearer tok" \
        --checks all --exclude-path /api/camera.mjpg
"""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
import schemathesis

from app.config import Settings
from app.main import create_app
from tests.api.utils import OPERATOR_TOKEN
from tests.service.server import Server, running_server

pytestmark = [pytest.mark.slow, pytest.mark.timeout(300)]

SEED = 0
SIM_SPEED = 1.0  # real time: a faster simulation takes CPU that the fuzzer and the server need
MAX_EXAMPLES = 5  # generated examples per operation, besides the coverage phase's cases
STATEFUL_SCENARIOS = 30
STATEFUL_STEPS = 6

# Operations the fuzzer does not call, and why.
EXCLUDED_PATHS = {
    "/api/camera.mjpg": "an MJPEG stream answers until the client leaves, so the checks never "
    "get a whole response to read (tests/api/routes/test_camera.py reads its frames)",
}
# Checks switched off for one operation, and why. Each is a rule JSON Schema cannot state, so a
# request the schema allows is still refused: 422 naming the field, as it should be.
EXCLUDED_CHECKS = {
    "POST /api/runs/exploration": {
        "positive_data_acceptance": "a paper schedule's k_max must be at least its k_min, and "
        "JSON Schema cannot compare two fields",
    },
    "POST /api/models": {
        "positive_data_acceptance": "n_states × len(seeds) ≤ 1000 relates two fields, and the "
        "fit checks its inputs against the runs' data (as many distinct start states as "
        "n_states, prev_action after h_bar for the product grounding)",
    },
    "POST /api/models/jobs": {
        "positive_data_acceptance": "the same inputs as POST /api/models, checked before the "
        "job starts",
    },
    "GET /api/models/{model_id}/regions": {
        "positive_data_acceptance": "x_max must be above x_min and y_max above y_min, and "
        "seed_index below the model's number of seeds",
    },
}


def fuzz_config() -> schemathesis.Config:
    """Every check on but EXCLUDED_CHECKS; deterministic: each run sends the same requests."""
    return schemathesis.Config.from_dict(
        {
            "seed": SEED,
            # As credentials rather than a plain header: the ignored_auth check then knows the
            # token valid, and probes each operation without it and with a wrong one (401).
            "auth": {"openapi": {"HTTPBearer": {"bearer": OPERATOR_TOKEN}}},
            "generation": {"max-examples": MAX_EXAMPLES, "deterministic": True, "database": "none"},
            "phases": {"examples": {"enabled": False}},  # the schema gives no examples
            "checks": {"enabled": True},
            "operations": [
                {"include-name": name, "checks": {check: {"enabled": False} for check in checks}}
                for name, checks in EXCLUDED_CHECKS.items()
            ],
        }
    )


def stateful_config_file(directory: Path) -> Path:
    """The same settings for the command line's stateful phase, as its TOML config file."""
    operations = "".join(
        f'[[operations]]\ninclude-name = "{name}"\n'
        + "".join(f"checks.{check}.enabled = false\n" for check in checks)
        for name, checks in EXCLUDED_CHECKS.items()
    )
    path = directory / "schemathesis.toml"
    path.write_text(
        f"seed = {SEED}\n"
        "[cache]\nenabled = false\n"  # no crash files left behind to replay in a later run
        f"[generation]\nmax-examples = {STATEFUL_SCENARIOS}\n"
        'deterministic = true\ndatabase = "none"\n'
        f"[phases.stateful]\nmax-steps = {STATEFUL_STEPS}\n"
        "[checks]\nenabled = true\n"  # here, not `--checks all`: that would undo the exclusions
        + operations
    )
    return path


def load_schema() -> schemathesis.BaseSchema:
    """The app's OpenAPI schema, read from the app rather than a server so that pytest can make
    one test per operation before any server runs (the first test checks it is the served one)."""
    app = create_app(Settings(token=OPERATOR_TOKEN, frontend_dir=Path("no-frontend")))
    loaded = schemathesis.openapi.from_dict(app.openapi(), config=fuzz_config())
    return loaded.exclude(path=list(EXCLUDED_PATHS))


schema = load_schema()


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    directory = tmp_path_factory.mktemp("fuzz")
    ui = directory / "ui"  # with a UI, as `make run` serves it: its files must take no API path
    ui.mkdir()
    (ui / "index.html").write_text("<title>Gyre</title>")
    env = {"GYRE_FIT_WARM_UP": "false", "GYRE_FRONTEND_DIR": str(ui)}
    db_url = f"sqlite:///{directory / 'gyre.db'}"
    with running_server(db_url, SIM_SPEED, directory / "log", env) as running:
        yield running


def test_the_schema_fuzzed_is_the_one_the_server_serves(server: Server) -> None:
    assert server.http.get("/openapi.json").json() == schema.raw_schema


@schema.parametrize()
def test_every_operation_keeps_its_contract(case: schemathesis.Case, server: Server) -> None:
    case.call_and_validate(base_url=server.url)


def test_chained_operations_keep_the_contract(server: Server, tmp_path: Path) -> None:
    """The stateful phase, through Schemathesis's command line: its engine takes a scenario that
    the live rig's changing state made go differently on a replay for what it is, where
    Hypothesis's state-machine runner stops the test with FlakyStrategyDefinition."""
    command = [sys.executable, "-m", "schemathesis.cli", "--no-color"]
    command += ["--config-file", str(stateful_config_file(tmp_path))]
    command += ["run", f"{server.url}/openapi.json", "--phases", "stateful", "--workers", "1"]
    command += ["--header", f"Authorization: Bearer {OPERATOR_TOKEN}"]
    command += [f"--exclude-path={path}" for path in EXCLUDED_PATHS]
    run = subprocess.run(
        command, cwd=tmp_path, capture_output=True, text=True, timeout=240, check=False
    )
    assert run.returncode == 0, run.stdout + run.stderr

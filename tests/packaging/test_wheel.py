"""The installed wheel is the whole product: the UI, the shipped grids, the Gymnasium
environment, data in the user's data directory and provenance that names the build."""

from __future__ import annotations

import json
import subprocess

import httpx
import pyarrow.parquet
import pytest
from playwright.sync_api import Browser, expect

from tests.api.utils import OPERATOR_HEADERS, OPERATOR_TOKEN
from tests.browser.conftest import REPO, sign_in
from tests.packaging.conftest import Installed
from tests.service.server import free_port
from tests.waiting import wait_until

pytestmark = pytest.mark.slow


def answers(url: str) -> bool:
    try:
        return httpx.get(url + "/api/rig", headers=OPERATOR_HEADERS, timeout=5).status_code == 200
    except httpx.TransportError:
        return False


def open_the_ui(browser: Browser, url: str) -> list[str]:
    """Opens `/` signed in as the operator; what went wrong: page errors, failed requests and
    answers ≥ 400, the UI's own API calls included."""
    context = browser.new_context(base_url=url)
    sign_in(context, OPERATOR_TOKEN)
    page = context.new_page()
    problems: list[str] = []
    page.on("pageerror", lambda error: problems.append(f"page error: {error}"))
    page.on("requestfailed", lambda request: problems.append(f"failed: {request.url}"))
    page.on(
        "response",
        lambda response: (
            response.status >= 400 and problems.append(f"{response.status}: {response.url}")
        ),
    )
    try:
        # The UI's first call (the rig's status) answered: its script runs and reaches the API.
        with page.expect_response(lambda answer: answer.url.endswith("/api/rig")) as rig:
            response = page.goto("/", wait_until="load")
        assert rig.value.status == 200
        assert response is not None and response.status == 200 and "<title>Gyre" in response.text()
        assets = page.eval_on_selector_all(
            "script[src], link[rel=stylesheet]", "nodes => nodes.map(n => n.src || n.href)"
        )
        assert len(assets) >= 2, f"the UI's script and style: {assets}"
        expect(page.locator("#app")).not_to_be_empty()  # and it drew its view
        found = list(problems)  # before closing, which aborts what is still under way
    finally:
        context.close()
    return found + [f"{code}: {a}" for a in assets if (code := httpx.get(a).status_code) != 200]


def test_gyre_serve_serves_the_ui_from_the_package(installed: Installed, browser: Browser) -> None:
    port = free_port()
    log = installed.workdir.parent / "serve.log"
    command = [str(installed.bin / "gyre"), "serve", "--port", str(port)]
    env = installed.env | {"GYRE_TOKEN": OPERATOR_TOKEN, "GYRE_FIT_WARM_UP": "false"}
    with log.open("w") as output:
        server = subprocess.Popen(
            command, cwd=installed.workdir, env=env, stdout=output, stderr=subprocess.STDOUT
        )
    url = f"http://127.0.0.1:{port}"
    try:
        wait_until(
            lambda: server.poll() is not None or answers(url), what="gyre serve", timeout_s=90
        )
        assert server.poll() is None, log.read_text()
        problems = open_the_ui(browser, url)
    finally:
        server.terminate()
        server.wait(timeout=30)
    assert not problems, problems
    data = installed.data_home / "gyre"
    assert f"Gyre's data directory: {data}; database: sqlite:///{data / 'gyre.db'}" in (
        log.read_text()
    )
    assert (data / "gyre.db").is_file()
    assert not any(installed.workdir.iterdir()), "nothing written where the command ran"


def test_gyre_study_runs_the_shipped_grid_by_name(installed: Installed) -> None:
    result = installed.run("gyre", "study", "--grid", "default", "--quick", "--quiet")
    assert result.returncode == 0, result.stderr
    out = installed.data_home / "gyre" / "studies" / "default-quick"
    assert f"→ {out}/cells.parquet" in result.stdout
    assert pyarrow.parquet.read_table(out / "cells.parquet").num_rows > 0
    assert not any(installed.workdir.iterdir())


def test_the_environment_makes_by_its_documented_id(installed: Installed) -> None:
    script = (
        "import gymnasium as gym\n"
        "env = gym.make('app.envs:gyre/BallSwing-v0', alpha=1.0, max_revolutions=2)\n"
        "observation, info = env.reset(seed=0)\n"
        "print(env.observation_space.contains(observation), env.step(1)[0].shape)\n"
    )
    result = installed.run("python", "-c", script)
    assert result.returncode == 0, result.stderr
    assert result.stdout.split()[0] == "True"


def test_provenance_names_the_version_and_commit_it_was_built_from(installed: Installed) -> None:
    script = (
        "import json\nfrom app.storage.provenance import code_version\n"
        "print(json.dumps(code_version()))"
    )
    result = installed.run("python", "-c", script)
    assert result.returncode == 0, result.stderr
    head = subprocess.run(
        ["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True, text=True, check=True
    ).stdout.strip()
    provenance = json.loads(result.stdout)
    assert provenance["version"] == installed.version
    assert provenance["commit"] == head and isinstance(provenance["dirty"], bool)

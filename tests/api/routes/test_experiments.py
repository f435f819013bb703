"""Experiments: the paper's experiment as a server-side job finds what `gyre reproduce` finds, one
at a time, started by the operator only, kept across servers, refused on a real rig."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from app.config import Settings
from app.experiments.reproduce import QUICK, reproduce
from app.experiments.runs import MAX_SEED
from app.main import create_app
from app.service.experiment_task import json_safe
from app.storage.db import make_engine, make_session_factory
from app.storage.experiments import SERVER_STOPPED
from app.storage.migrate import upgrade
from app.storage.models import ExperimentRow, ModelRow, PolicyRow
from tests.api.utils import VIEWER_TOKEN, error_fields, getter, operator_client
from tests.waiting import PATIENCE_S, wait_until

QUICK_SEED = 1
# A quick experiment is some 15 s of two niced worker processes on an idle machine; a machine
# busy with everyone's tests gives it a few minutes (the tests that wait for one are slow).
EXPERIMENT_PATIENCE_S = 5 * PATIENCE_S
EXAMPLES = Path(__file__).resolve().parents[3] / "examples"


def wait_for_experiment(client: TestClient, experiment_id: int) -> dict:
    return wait_until(
        getter(client, f"/api/experiments/{experiment_id}"),
        lambda experiment: experiment["status"] != "running",
        f"experiment {experiment_id} to end",
        timeout_s=EXPERIMENT_PATIENCE_S,
        interval_s=0.2,
    )


def start(client: TestClient, seed: int = QUICK_SEED, size: str = "quick") -> dict:
    response = client.post("/api/experiments", json={"seed": seed, "size": size})
    assert response.status_code == 202, response.text
    return response.json()


@pytest.mark.slow
def test_the_job_finds_what_gyre_reproduce_finds_for_the_seed(
    client: TestClient, tmp_path: Path
) -> None:
    started = start(client)
    assert started["status"] == "running" and started["settings"]["k_max"] == QUICK.k_max
    done = wait_for_experiment(client, started["id"])
    assert done["status"] == "done", done["error"]
    direct = reproduce(tmp_path, QUICK_SEED, QUICK)
    direct.pop("seconds")
    assert direct.pop("rig") == started["rig"]  # results.json names its rig; the job is kept by it
    expected = json.loads(json.dumps(json_safe(direct)))
    seed_models = [row.pop("models") for row in expected["alphas"]]
    assert done["results"] == expected  # equal, not approximately: the same pipeline and seed
    # Table 1 as table1.md has it, and Figure 3's lines from the same H̄ and C̄.
    markdown = (tmp_path / "table1.md").read_text().splitlines()
    cells = [[cell.strip() for cell in line.strip("|").split("|")] for line in markdown[:5]]
    assert [cells[0], *cells[2:5]] == [done["table1"]["columns"], *done["table1"]["rows"]]
    lines = {line["label"]: line for line in done["figure3"]}
    assert lines["exploration π_E"]["h_bar"] == expected["exploration"]["h_bar"]
    for row in expected["alphas"]:
        line = lines[f"π*{row['alpha']:g} (α = {row['alpha']:g})"]
        assert (line["alpha"], line["h_bar"], line["c_bar"]) == (
            row["alpha"],
            row["h_bar"],
            row["c_bar"],
        )
    assert [stage["name"] for stage in done["stages"]] == [
        "explore",
        "fit",
        "evaluate",
        "refine oracle",
    ]
    assert all(stage["ended_s"] >= stage["started_s"] for stage in done["stages"])
    # Each α's model is an ordinary stored model (the same fit), and a policy of this rig runs it.
    with client.app.state.session_factory() as session:
        for alpha_row, seeds, model_id, policy_id in zip(
            expected["alphas"], seed_models, done["model_ids"], done["policy_ids"], strict=True
        ):
            model = session.get(ModelRow, model_id)
            policy = session.get(PolicyRow, policy_id)
            assert model.alpha == alpha_row["alpha"] and model.fit["seed_models"] == seeds
            assert model.provenance["experiment"] == {"id": done["id"], "seed": QUICK_SEED}
            assert policy.model_id == model_id and policy.rig == "sim"
            assert policy.label.startswith(f"experiment {done['id']}, α = {alpha_row['alpha']:g}")
    activated = client.post(f"/api/policies/{done['policy_ids'][1]}/activate")
    assert activated.status_code == 200, activated.text


def test_bad_requests_are_refused_naming_the_field(client: TestClient) -> None:
    for body, field in [
        ({"seed": -1}, "seed"),
        ({"seed": MAX_SEED + 1}, "seed"),
        ({"seed": "1"}, "seed"),
        ({"seed": True}, "seed"),
        ({"size": "huge"}, "size"),
        ({"size": "quick", "revolutions": 10}, "revolutions"),
    ]:
        response = client.post("/api/experiments", json=body)
        assert response.status_code == 422, body
        assert error_fields(response) == [field], body
    assert client.get("/api/experiments").json()["total"] == 0


def test_a_viewer_may_watch_but_not_start_or_cancel(client: TestClient) -> None:
    viewer = {"Authorization": f"Bearer {VIEWER_TOKEN}"}
    refused = client.post("/api/experiments", json={"size": "quick"}, headers=viewer)
    assert refused.status_code == 403
    started = start(client)
    assert client.get("/api/experiments", headers=viewer).json()["items"][0]["id"] == started["id"]
    assert client.get(f"/api/experiments/{started['id']}", headers=viewer).status_code == 200
    assert (
        client.post(f"/api/experiments/{started['id']}/cancel", headers=viewer).status_code == 403
    )
    assert client.post(f"/api/experiments/{started['id']}/cancel").status_code == 200


def test_one_experiment_at_a_time_and_a_cancelled_one_keeps_what_it_stored(
    client: TestClient,
) -> None:
    first = start(client)
    second = client.post("/api/experiments", json={"size": "quick"})
    assert second.status_code == 409
    assert f"experiment {first['id']} is running" in second.json()["detail"]
    cancelled = client.post(f"/api/experiments/{first['id']}/cancel")
    assert cancelled.status_code == 200, cancelled.text
    assert cancelled.json()["status"] == "cancelled"
    assert cancelled.json()["error"] == "cancelled by the operator"
    again = client.post(f"/api/experiments/{first['id']}/cancel")
    assert again.status_code == 409 and "is cancelled, not running" in again.json()["detail"]
    assert client.post("/api/experiments/99/cancel").status_code == 404
    assert client.get("/api/experiments/99").status_code == 404
    # The next one may start, in a worker process of its own.
    third = start(client)
    assert client.post(f"/api/experiments/{third['id']}/cancel").json()["status"] == "cancelled"
    listed = client.get("/api/experiments").json()
    assert [item["id"] for item in listed["items"]] == [third["id"], first["id"]]


def test_an_experiment_left_running_by_a_dead_server_is_failed_at_start_up(
    settings: Settings,
) -> None:
    upgrade(settings.db_url)
    engine = make_engine(settings.db_url)
    with make_session_factory(engine).begin() as session:
        for rig in ("sim", "lab2"):  # another rig's is its own server's to end
            session.add(
                ExperimentRow(
                    rig=rig,
                    status="running",
                    size="paper",
                    seed=0,
                    settings={},
                    stage="evaluate",
                    results={"transitions": 530},
                )
            )
    engine.dispose()
    with operator_client(create_app(settings)) as client:
        ours, theirs = client.get("/api/experiments").json()["items"][::-1]
        assert (ours["status"], ours["error"], ours["stage"]) == (
            "failed",
            SERVER_STOPPED,
            "evaluate",
        )
        assert ours["ended_at"] is not None
        assert client.get(f"/api/experiments/{ours['id']}").json()["results"] == {
            "transitions": 530
        }
        assert theirs["status"] == "running"


@pytest.mark.slow
def test_an_experiment_outlives_its_page_and_a_stopped_server_fails_it(settings: Settings) -> None:
    with operator_client(create_app(settings)) as client:
        started = start(client)
        explored = wait_until(
            getter(client, f"/api/experiments/{started['id']}"),
            lambda experiment: "transitions" in experiment["results"],
            "the exploration's transitions",
            timeout_s=EXPERIMENT_PATIENCE_S,
        )
    with operator_client(create_app(settings)) as client:
        stopped = client.get(f"/api/experiments/{started['id']}").json()
    assert stopped["status"] == "failed" and stopped["error"] == SERVER_STOPPED
    assert stopped["results"]["transitions"] == explored["results"]["transitions"]
    assert stopped["stages"][0]["name"] == "explore"


def test_a_real_rig_refuses_the_experiment(tmp_path: Path, settings: Settings) -> None:
    real = settings.model_copy(update={"rig": str(EXAMPLES / "rig-minissc.toml")})
    with operator_client(create_app(real)) as client:
        response = client.post("/api/experiments", json={"size": "quick"})
    assert response.status_code == 409
    assert "drives the real rig 'minissc-rig'" in response.json()["detail"]
    assert "simulated rig only" in response.json()["detail"]

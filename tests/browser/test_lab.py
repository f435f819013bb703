"""A lab of rigs in a real Chromium: every rig's runs listed and filtered, provenance on the run
and model pages, another rig's policy greyed out, and the Data view's dataset download."""

from __future__ import annotations

import json
import zipfile
from datetime import timedelta

import pytest
from playwright.sync_api import Page, expect

from app.storage.db import make_engine, make_session_factory
from app.storage.models import PolicyRow, RigLease, Run, TransitionRow, utc_now
from tests.browser.conftest import Rest

pytestmark = [pytest.mark.slow, pytest.mark.timeout(300)]
OTHER_RIG = "lab2"


@pytest.fixture(scope="session")
def other_rig(database_url: str, explored_run: int) -> dict:
    """What a second server, for rig lab2 on the same database, would have written: a run of 3
    transitions (stopped, so that no fixture takes it for the sim rig's exploration), a policy,
    and its lease, renewed a minute ago (that server has stopped since)."""
    renewed = utc_now() - timedelta(minutes=1)
    engine = make_engine(database_url)
    with make_session_factory(engine).begin() as session:
        run = Run(
            rig=OTHER_RIG,
            kind="exploration",
            status="aborted",
            reason="stopped",
            schedule="plan",
            params={"schedule": "plan", "plan": "a1*3"},
            revolutions_done=3,
            revolutions_planned=10,
            feature_names=["h_bar"],
            provenance={"rig_name": OTHER_RIG, "gyre": {"version": "0.0.1", "commit": None}},
        )
        policy = PolicyRow(rig=OTHER_RIG, kind="constant", params={"action": "a1"}, label="lab a1")
        session.add_all([run, policy])
        session.flush()
        session.add_all(
            TransitionRow(
                run_id=run.id,
                index=i,
                action="a1",
                cost=5.0,
                start_h_bar=10.0 + i,
                h_bar=11.0 + i,
                start_features=[10.0 + i],
                features=[11.0 + i],
                valid=True,
            )
            for i in range(3)
        )
        session.add(
            RigLease(
                rig=OTHER_RIG,
                holder="lab2-server",
                host="lab-pc",
                pid=4242,
                since=renewed - timedelta(hours=2),
                renewed_at=renewed,
                expires_at=renewed + timedelta(seconds=15),
            )
        )
        ids = {"run": run.id, "policy": policy.id}
    engine.dispose()
    return ids


def test_the_runs_table_lists_both_rigs_and_filters_by_rig(
    page: Page, explored_run: int, other_rig: dict
) -> None:
    page.goto("/#/data")
    expect(page.get_by_test_id("rig-name")).to_have_text("sim")  # the rig this server drives
    table = page.get_by_test_id("runs-table")
    expect(table.get_by_test_id(f"run-rig-{explored_run}")).to_have_text("sim")
    expect(table.get_by_test_id(f"run-rig-{other_rig['run']}")).to_have_text(OTHER_RIG)

    page.get_by_test_id("runs-table-rig").select_option(OTHER_RIG)
    expect(table.locator("tbody tr")).to_have_count(1)
    expect(table.get_by_test_id(f"run-rig-{other_rig['run']}")).to_be_visible()
    page.get_by_test_id("runs-table-rig").select_option("sim")
    expect(table.get_by_test_id(f"run-rig-{explored_run}")).to_be_visible()
    expect(table.get_by_test_id(f"run-rig-{other_rig['run']}")).to_have_count(0)
    expect(table.locator("[data-testid^=run-rig-]")).to_have_text(
        ["sim"] * table.locator("tbody tr").count()
    )


def test_the_run_page_shows_what_produced_the_run(
    page: Page, rest: Rest, explored_run: int, other_rig: dict
) -> None:
    provenance = rest.get(f"/api/runs/{explored_run}")["provenance"]
    page.goto("/#/data")
    page.get_by_test_id(f"open-run-{explored_run}").click()
    expect(page.get_by_test_id("run-page")).to_have_attribute("data-run-id", str(explored_run))
    expect(page.get_by_test_id("run-rig")).to_have_text("sim")
    expect(page.get_by_test_id("provenance-rig")).to_have_text("sim")
    expect(page.get_by_test_id("provenance-rig-kind")).to_have_text("sim")
    expect(page.get_by_test_id("provenance-version")).to_have_text(provenance["gyre"]["version"])
    commit = provenance["gyre"]["commit"]
    expect(page.get_by_test_id("provenance-commit")).to_contain_text(
        commit or "not run from a checkout"
    )
    expect(page.get_by_test_id("provenance-sim-seed")).to_have_text(str(provenance["sim"]["seed"]))
    json_block = page.get_by_test_id("provenance-json")
    expect(json_block).to_be_hidden()  # collapsed until opened
    page.get_by_test_id("provenance-details").locator("summary").click()
    expect(json_block).to_contain_text('"min_brightness"')
    assert json.loads(json_block.text_content()) == provenance
    expect(page.get_by_test_id("run-other-rig")).to_have_count(0)

    page.goto(f"/#/runs/{other_rig['run']}")
    expect(page.get_by_test_id("run-rig")).to_have_text(OTHER_RIG)
    expect(page.get_by_test_id("run-other-rig")).to_contain_text("cannot control that rig")
    expect(page.get_by_test_id("provenance-rig")).to_have_text(OTHER_RIG)


def test_the_model_page_shows_the_code_and_inputs_of_the_fit(
    page: Page, fitted_model: dict, other_rig: dict
) -> None:
    provenance = fitted_model["provenance"]
    page.goto("/#/models")
    page.get_by_test_id("models-rig").select_option(OTHER_RIG)
    expect(page.get_by_test_id("models-table")).to_contain_text("no models yet")
    page.get_by_test_id("models-rig").select_option("sim")
    expect(page.get_by_test_id(f"model-rigs-{fitted_model['id']}")).to_have_text("sim")
    page.get_by_test_id(f"open-model-{fitted_model['id']}").click()
    expect(page.get_by_test_id("model-rigs")).to_have_text("sim")
    expect(page.get_by_test_id("provenance-sha256")).to_have_text(
        provenance["transitions"]["sha256"]
    )
    expect(page.get_by_test_id("provenance-transitions")).to_have_text(
        str(fitted_model["transitions_used"])
    )
    commit = provenance["gyre"]["commit"]
    expect(page.get_by_test_id("provenance-commit")).to_contain_text(
        commit or "not run from a checkout"
    )
    expect(page.get_by_test_id("provenance-version")).to_have_text(provenance["gyre"]["version"])


def test_another_rigs_policy_is_shown_but_cannot_be_activated(
    page: Page, rest: Rest, other_rig: dict
) -> None:
    page.goto("/#/policies")
    activate = page.get_by_test_id(f"activate-{other_rig['policy']}")
    expect(activate).to_be_disabled()
    expect(activate).to_have_attribute(
        "title",
        f"a policy of rig {OTHER_RIG}: only its own server activates it (this one drives sim)",
    )
    option = page.get_by_test_id("select-eval-policy").locator(
        f"option[value='{other_rig['policy']}']"
    )
    expect(option).to_be_disabled()
    status, refused = rest.call("POST", f"/api/policies/{other_rig['policy']}/activate")
    assert status == 409, refused


def test_the_dataset_download_holds_the_chosen_runs(
    page: Page, explored_run: int, other_rig: dict, tmp_path
) -> None:
    page.goto("/#/data")
    table = page.get_by_test_id("runs-table")
    expect(table.get_by_test_id(f"run-check-{explored_run}")).to_be_visible()
    chosen = {explored_run, other_rig["run"]}
    for box in table.locator("input[type=checkbox]").all():
        box.set_checked(int(box.get_attribute("value")) in chosen)
    button = page.get_by_test_id("download-dataset")
    expect(button).to_have_text("Download dataset (2 runs)")
    with page.expect_download() as download_info:
        button.click()
    path = tmp_path / download_info.value.suggested_filename
    download_info.value.save_as(path)
    with zipfile.ZipFile(path) as dataset:
        manifest = json.loads(dataset.read("gyre-dataset/manifest.json"))
        assert "gyre-dataset/transitions.parquet" in dataset.namelist()
    assert sorted(run["id"] for run in manifest["runs"]) == sorted(chosen)
    assert manifest["rigs"] == sorted(["sim", OTHER_RIG])
    for box in table.locator("input[type=checkbox]").all():
        box.uncheck()
    expect(button).to_be_disabled()

"""Policies view in a real Chromium: a model's policy is created, activated, evaluated, plotted."""

from __future__ import annotations

import pytest
from playwright.sync_api import Page, expect

from tests.browser.conftest import Rest

pytestmark = [pytest.mark.slow, pytest.mark.timeout(300)]

EVALUATION_REVOLUTIONS = 60
EVALUATION_ALPHA = 1


def test_policy_from_the_model_is_activated_evaluated_and_plotted(
    page: Page, rest: Rest, fitted_model: dict
) -> None:
    page.goto("/#/policies")
    plot = page.get_by_test_id("fig3-plot")
    expect(page.get_by_test_id("policies-table")).to_be_visible()
    expect(page.get_by_test_id("select-policy_kind")).to_be_visible()
    before = {p["id"] for p in rest.get("/api/policies")["items"]}
    evaluations = [r for r in rest.get("/api/runs")["items"] if r["kind"] == "evaluation"]
    evaluated_before = {r["policy_id"] for r in evaluations if r["h_bar"] is not None}
    expect(plot).to_have_attribute("data-policies", str(len(evaluated_before)))

    page.get_by_test_id("select-policy_kind").select_option("model")
    page.get_by_test_id("select-policy-model").select_option(str(fitted_model["id"]))
    page.get_by_test_id("create-policy").click()
    activate = page.locator("[data-testid^=activate-]")
    expect(activate).not_to_have_count(0)
    created = [p for p in rest.get("/api/policies")["items"] if p["id"] not in before]
    assert len(created) == 1 and created[0]["model_id"] == fitted_model["id"], created
    policy_id = created[0]["id"]

    page.get_by_test_id(f"activate-{policy_id}").click()
    expect(page.get_by_test_id(f"policy-active-{policy_id}")).to_be_visible()
    assert rest.get("/api/rig")["active_policy_id"] == policy_id

    page.get_by_test_id("select-eval-policy").select_option(str(policy_id))
    page.get_by_test_id("input-eval_revolutions").fill(str(EVALUATION_REVOLUTIONS))
    page.get_by_test_id("input-eval_alpha").fill(str(EVALUATION_ALPHA))
    page.get_by_test_id("start-evaluation").click()
    expect(page.get_by_test_id("error-message")).to_be_hidden()
    progress = page.get_by_test_id("eval-progress")
    expect(progress).to_have_attribute("data-planned", str(EVALUATION_REVOLUTIONS))
    expect(progress).to_have_attribute("data-done", str(EVALUATION_REVOLUTIONS), timeout=120_000)

    runs = rest.get("/api/runs")["items"]
    run = rest.wait_run(next(r["id"] for r in runs if r["policy_id"] == policy_id))
    assert run["status"] == "completed" and run["r_bar"] is not None
    expect(plot).to_have_attribute("data-policies", str(len(evaluated_before | {policy_id})))
    measured = sum(
        1
        for r in rest.get("/api/runs")["items"]
        if r["kind"] == "evaluation" and r["r_bar"] is not None
    )
    expect(plot).to_have_attribute("data-measured", str(measured))
    row = page.get_by_test_id("evaluations-table").locator("tr", has_text=f"{run['r_bar']:.2f}")
    expect(row.first).to_be_visible()


def test_activating_a_policy_switches_the_running_control_run(page: Page, rest: Rest) -> None:
    holding = rest.post("/api/policies", {"kind": "constant", "action": "a0"})
    driving = rest.post("/api/policies", {"kind": "constant", "action": "a1"})
    page.goto("/#/policies")
    page.get_by_test_id("select-eval-policy").select_option(str(driving["id"]))
    page.get_by_test_id("start-control").click()
    status = page.get_by_test_id("control-status")
    expect(status).to_contain_text(f"with {driving['label']}: ")
    first = rest.get("/api/rig")["run"]

    page.get_by_test_id(f"activate-{holding['id']}").click()
    expect(status).to_contain_text(f"with {holding['label']}: ")
    expect(page.get_by_test_id("error-message")).to_be_hidden()
    ended = rest.wait_run(first["id"])
    assert ended["status"] == "completed" and ended["reason"] == f"replaced by {holding['label']}"
    second = rest.get("/api/rig")["run"]
    assert second["policy_id"] == holding["id"] and second["status"] == "running"
    rest.post("/api/rig/stop")
    expect(status).to_contain_text("aborted (stopped)")

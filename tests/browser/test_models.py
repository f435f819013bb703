"""Models view in a real Chromium: fitting α = 1 shows N_s states, a policy and θ."""

from __future__ import annotations

import re

import pytest
from playwright.sync_api import Page, expect

from tests.browser.conftest import FIT_ALPHA, FIT_STATES, Rest

pytestmark = [pytest.mark.slow, pytest.mark.timeout(300)]


def test_fit_with_alpha_one_shows_the_states_the_policy_and_theta(
    page: Page, rest: Rest, explored_run: int
) -> None:
    page.goto("/#/models")
    runs = page.get_by_test_id("fit-runs")
    expect(runs.get_by_test_id(f"run-check-{explored_run}")).to_be_visible()
    for box in runs.locator("input[type=checkbox]").all():
        box.uncheck()
    page.get_by_test_id("fit-model").click()
    refusal = page.get_by_test_id("error-message")
    expect(refusal).to_be_visible()
    expect(refusal).to_contain_text("run_ids")

    runs.get_by_test_id(f"run-check-{explored_run}").check()
    page.get_by_test_id("input-alpha").fill(str(FIT_ALPHA))
    page.get_by_test_id("input-n_states").fill(str(FIT_STATES))
    page.get_by_test_id("select-method").select_option("kmeans")
    page.get_by_test_id("input-seeds").fill("0,1,2")

    page.get_by_test_id("fit-model").click()
    expect(page.get_by_test_id("fit-progress")).to_contain_text("fitting")
    expect(page).to_have_url(re.compile(r"#/models/\d+$"), timeout=120_000)
    model_id = int(page.url.rsplit("/", 1)[1])
    model = rest.get(f"/api/models/{model_id}")
    assert model["alpha"] == FIT_ALPHA
    assert model["run_ids"] == [explored_run]

    states = page.get_by_test_id("model-states")
    expect(states).to_have_attribute("data-n-states", str(FIT_STATES))
    expect(states.locator("tbody tr")).to_have_count(FIT_STATES)
    policy = page.get_by_test_id("model-policy")
    expect(policy).to_have_text(re.compile(rf"^(a[01] ){{{FIT_STATES - 1}}}a[01]$"))
    if model["theta"] is not None:
        expected_theta = f"{model['theta']:.2f}"
    else:  # θ = +∞ (a1 everywhere), or no single threshold over the seeds
        expected_theta = "∞" if model["theta_is_infinite"] else "—"
    expect(page.get_by_test_id("model-theta")).to_have_text(expected_theta)
    expect(page.locator(".heatmap")).to_have_count(2)
    for seed in model["seeds"]:
        expect(page.get_by_test_id(f"seed-tab-{seed}")).to_be_visible()

"""Models view in a real Chromium: a fit shows its stages as it goes, then the model (N_s
states, a policy and θ); a feature the chosen runs lack is refused by the features field."""

from __future__ import annotations

import re

import pytest
from playwright.sync_api import Page, expect

from app.storage.db import make_engine, make_session_factory
from tests.api.utils import add_run_without_richer_features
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

    expect(page.get_by_test_id("live-connection")).to_have_text("live ●")
    page.get_by_test_id("fit-model").click()
    fitted = page.get_by_test_id("fitted-model")
    expect(fitted).to_be_visible(timeout=120_000)
    progress = page.get_by_test_id("fit-progress")
    expect(progress).to_have_attribute("data-done", "9")  # ground, estimate, solve × 3 seeds
    expect(progress).to_have_attribute("data-planned", "9")
    expect(progress).to_contain_text(re.compile(r"9 / 9 stages · model \d+ fitted in \d+\.\d s"))
    stages = page.get_by_test_id("fit-stages").locator("li")
    expect(stages.first).to_have_text(
        re.compile(rf"^\d+\.\d s seed 0: grounded {FIT_STATES} states$")
    )
    expect(stages.nth(1)).to_have_text(re.compile(r"^\d+\.\d s seed 0: estimated the MDP$"))
    expect(stages.last).to_have_text(re.compile(r"s stored$"))
    assert stages.count() >= 3
    link = fitted.get_by_test_id("open-fitted-model")
    model_id = int(link.get_attribute("href").rsplit("/", 1)[1])
    model = rest.get(f"/api/models/{model_id}")
    assert model["alpha"] == FIT_ALPHA
    assert model["run_ids"] == [explored_run]
    assert model["features"] == ["h_bar"]

    states = fitted.get_by_test_id("model-states")
    expect(states).to_have_attribute("data-n-states", str(FIT_STATES))
    expect(states.locator("tbody tr")).to_have_count(FIT_STATES)
    policy = fitted.get_by_test_id("model-policy")
    expect(policy).to_have_text(re.compile(rf"^(a[01] ){{{FIT_STATES - 1}}}a[01]$"))
    if model["theta"] is not None:
        expected_theta = f"{model['theta']:.2f}"
    else:  # θ = +∞ (a1 everywhere), or no single threshold over the seeds
        expected_theta = "∞" if model["theta_is_infinite"] else "—"
    expect(fitted.get_by_test_id("model-theta")).to_have_text(expected_theta)
    expect(fitted.locator(".heatmap")).to_have_count(2)
    for seed in model["seeds"]:
        expect(fitted.get_by_test_id(f"seed-tab-{seed}")).to_be_visible()
    link.click()
    expect(page).to_have_url(re.compile(rf"#/models/{model_id}$"))
    expect(page.get_by_test_id("model-states").locator("tbody tr")).to_have_count(FIT_STATES)


@pytest.fixture(scope="module")
def old_run(database_url: str, base_url: str) -> int:
    """An exploration recorded before the richer features: H̄ and the spread of H only."""
    engine = make_engine(database_url)
    try:
        with make_session_factory(engine).begin() as session:
            run = add_run_without_richer_features(session)
        return run.id
    finally:
        engine.dispose()


def test_a_feature_a_chosen_run_lacks_is_refused_by_the_features_field(
    page: Page, explored_run: int, old_run: int
) -> None:
    page.goto("/#/models")
    runs = page.get_by_test_id("fit-runs")
    expect(runs.get_by_test_id(f"run-check-{old_run}")).to_be_visible()
    for box in runs.locator("input[type=checkbox]").all():
        box.set_checked(box.get_attribute("value") == str(old_run))
    phase = page.get_by_test_id("feature-phase")
    expect(phase).to_be_disabled()
    expect(page.get_by_test_id("feature-note-phase")).to_have_text("(not recorded)")
    expect(page.get_by_test_id("feature-h_std")).to_be_enabled()

    runs.get_by_test_id(f"run-check-{explored_run}").check()
    expect(phase).to_be_enabled()
    expect(page.get_by_test_id("feature-note-phase")).to_have_text(f"(not in run {old_run})")
    phase.check()
    page.get_by_test_id("input-seeds").fill("0")
    page.get_by_test_id("fit-model").click()
    refusal = page.get_by_test_id("field-error-features")
    expect(refusal).to_be_visible()
    expect(refusal).to_contain_text(f"run {old_run} did not record the feature 'phase'")
    expect(page.get_by_test_id("fit-progress")).to_have_text("fit refused")
    expect(page.get_by_test_id("fitted-model")).to_be_hidden()

    phase.uncheck()
    page.get_by_test_id("feature-h_std").check()
    page.get_by_test_id("input-n_states").fill("4")
    page.get_by_test_id("fit-model").click()
    expect(page.get_by_test_id("fitted-model")).to_be_visible(timeout=120_000)
    expect(refusal).to_be_hidden()
    expect(page.get_by_test_id("models-table")).to_contain_text("h_bar, h_std")

"""Data view in a real Chromium: Figure 2 plots every valid transition of the chosen run."""

from __future__ import annotations

import pytest
from playwright.sync_api import Page, expect

from tests.browser.conftest import Rest

pytestmark = [pytest.mark.slow, pytest.mark.timeout(300)]


def test_transition_plot_shows_as_many_points_as_the_run_has_valid_transitions(
    page: Page, rest: Rest, explored_run: int, fitted_model: dict
) -> None:
    transitions = rest.get(f"/api/runs/{explored_run}/transitions")["items"]
    valid = [t for t in transitions if t["valid"] and None not in (t["start_h_bar"], t["h_bar"])]
    assert valid, "the exploration recorded no valid transitions"

    page.goto("/#/data")
    table = page.get_by_test_id("runs-table")
    expect(table.get_by_test_id(f"run-check-{explored_run}")).to_be_visible()
    for box in table.locator("input[type=checkbox]").all():
        box.set_checked(box.get_attribute("value") == str(explored_run))

    plot = page.get_by_test_id("fig2-plot")
    expect(plot).to_have_attribute("data-runs", str(explored_run))
    expect(plot).to_have_attribute("data-points", str(len(valid)))
    a1 = sum(t["action"] == "a1" for t in valid)
    expect(plot).to_have_attribute("data-points-a1", str(a1))
    expect(plot).to_have_attribute("data-points-a0", str(len(valid) - a1))
    expect(plot.locator("canvas")).to_be_visible()

    page.get_by_test_id("select-model").select_option(str(fitted_model["id"]))
    expect(plot).to_have_attribute("data-states", str(len(fitted_model["per_seed"][0]["centers"])))
    expect(plot).to_have_attribute("data-points", str(len(valid)))

    csv_link = table.locator(f"a[href='/api/runs/{explored_run}/transitions?format=csv']")
    expect(csv_link).to_be_visible()

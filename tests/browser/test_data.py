"""Data view in a real Chromium: Figure 2 plots every valid transition of the chosen run."""

from __future__ import annotations

from pathlib import Path

import pytest
from playwright.sync_api import Page, expect

from tests.browser.conftest import Rest, screenshot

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


# The share of the state plot's canvas in either action's region fill (the canvas is transparent:
# the fills are their colours at 16 % alpha, points and lines are opaque).
TINTED_SHARE_JS = """(canvas) => {
  const { data } = canvas.getContext("2d").getImageData(0, 0, canvas.width, canvas.height);
  const fills = [[31, 95, 191], [194, 65, 12]];
  let tinted = 0;
  for (let i = 0; i < data.length; i += 4) {
    const near = (c) =>
      Math.abs(data[i] - c[0]) + Math.abs(data[i + 1] - c[1]) + Math.abs(data[i + 2] - c[2]) <= 24;
    if (data[i + 3] >= 30 && data[i + 3] <= 60 && fills.some(near)) tinted++;
  }
  return tinted / (data.length / 4);
}"""


def test_state_space_plots_h_bar_against_a_chosen_feature_over_the_models_regions(
    page: Page, rest: Rest, explored_run: int, tmp_path: Path
) -> None:
    body = {"run_ids": [explored_run], "alpha": 1.0, "n_states": 6, "seeds": [0]}
    model = rest.post("/api/models", body | {"features": ["h_bar", "phase"]})
    names = rest.get(f"/api/runs/{explored_run}")["feature_names"]
    x_at, y_at = names.index("h_bar"), names.index("phase_cos")
    transitions = rest.get(f"/api/runs/{explored_run}/transitions")["items"]
    valid = [
        t
        for t in transitions
        if t["valid"] and None not in (t["start_features"][x_at], t["start_features"][y_at])
    ]

    page.goto("/#/data")
    table = page.get_by_test_id("runs-table")
    expect(table.get_by_test_id(f"run-check-{explored_run}")).to_be_visible()
    for box in table.locator("input[type=checkbox]").all():
        box.set_checked(box.get_attribute("value") == str(explored_run))
    plot = page.get_by_test_id("state-plot")
    page.get_by_test_id("select-second-feature").select_option("phase_cos")
    expect(plot).to_have_attribute("data-y", "phase_cos")
    expect(plot).to_have_attribute("data-points", str(len(valid)))
    canvas = plot.locator("canvas")
    assert canvas.evaluate(TINTED_SHARE_JS) < 0.01

    page.get_by_test_id("select-model").select_option(str(model["id"]))
    expect(plot).to_have_attribute("data-region-cells", str(120 * 60))
    assert int(plot.get_attribute("data-region-states")) > 1
    a0, a1 = (int(plot.get_attribute(f"data-region-{a}")) for a in ("a0", "a1"))
    assert a0 + a1 == 120 * 60
    note = page.get_by_test_id("regions-note")
    expect(note).to_contain_text(f"Model {model['id']}, seed 0")
    expect(note).to_contain_text("phase_sin at")
    assert canvas.evaluate(TINTED_SHARE_JS) > 0.3
    screenshot(page, tmp_path, "state-space-phase_cos")

    page.get_by_test_id("select-second-feature").select_option("h_slope")
    expect(plot).to_have_attribute("data-y", "h_slope")
    expect(note).to_contain_text("policy does not read h_slope")
    expect(plot).to_have_attribute("data-region-cells", str(120 * 60))


def test_the_operator_deletes_a_run_from_its_page(page: Page, rest: Rest) -> None:
    run = rest.post("/api/runs/exploration", {"schedule": "plan", "plan": "a1*2"})
    rest.wait_run(run["id"])
    page.goto(f"/#/runs/{run['id']}")
    dialogs: list[str] = []

    def confirm(dialog) -> None:
        dialogs.append(dialog.message)
        dialog.accept()

    page.once("dialog", confirm)
    page.get_by_test_id("run-delete").click()
    expect(page.get_by_test_id("runs-table")).to_be_visible()  # back on the Data page
    assert dialogs == [f"Delete run {run['id']} with its transitions and frames?"]
    assert rest.call("GET", f"/api/runs/{run['id']}")[0] == 404

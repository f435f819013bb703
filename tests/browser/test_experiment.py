"""The paper's experiment from the browser (Experiment view): the quick experiment started from
the form shows its stages as they go and fills in Table 1 and Figure 3; the page reloaded while
it runs shows the same experiment going on, and it ends with the API's numbers."""

from __future__ import annotations

import itertools
import json
import re
from pathlib import Path

import pytest
from playwright.sync_api import Page, expect

from tests.browser.conftest import Rest, screenshot

pytestmark = [pytest.mark.slow, pytest.mark.timeout(900)]

SEED = 2
# A quick experiment takes some 15 s of a quiet machine's spare CPU, minutes of a busy one's.
EXPERIMENT_MS = 600_000
STAGES = ["explore", "fit", "evaluate", "refine oracle"]
# What the page shows, each time it changes, kept in the tab's sessionStorage across a reload
# ("load" at each page load): [experiment heading, stages listed, Table 1's cells of ours
# filled, Figure 3's policies, status].
RECORD_SHOWN = """
sessionStorage.setItem("shown", JSON.stringify([
  ...JSON.parse(sessionStorage.getItem("shown") || "[]"), "load"]));
new MutationObserver(() => {
  const get = (id) => document.querySelector(`[data-testid="${id}"]`);
  const [heading, table, figure, status] = ["experiment-heading", "experiment-table1",
    "experiment-fig3", "experiment-status"].map(get);
  if (!heading || !table || !figure || !status || !status.dataset.status) return;
  const stages = document.querySelectorAll('[data-testid="experiment-stages"] li').length;
  const state = [heading.textContent, stages, Number(table.dataset.filled),
                 Number(figure.dataset.policies), status.dataset.status];
  const shown = JSON.parse(sessionStorage.getItem("shown"));
  if (JSON.stringify(shown[shown.length - 1]) !== JSON.stringify(state)) {
    sessionStorage.setItem("shown", JSON.stringify([...shown, state]));
  }
}).observe(document, { subtree: true, childList: true, attributes: true, characterData: true });
"""


def shown_per_load(page: Page, heading: str) -> list[list[list]]:
    """What each page load showed of the experiment headed `heading`, in order."""
    loads: list[list[list]] = []
    for item in json.loads(page.evaluate("sessionStorage.getItem('shown')")):
        if item == "load":
            loads.append([])
        elif item[0] == heading:
            loads[-1].append(item[1:])
    return [states for states in loads if states]


def test_the_quick_experiment_runs_from_the_form_and_outlives_a_reload(
    page: Page, rest: Rest, tmp_path: Path
) -> None:
    page.add_init_script(RECORD_SHOWN)
    page.goto("/#/experiment")
    expect(page.get_by_test_id("experiments-table")).to_be_visible()
    page.get_by_test_id("input-seed").fill(str(SEED))
    page.get_by_test_id("select-size").select_option("quick")
    page.get_by_test_id("start-experiment").click()
    status = page.get_by_test_id("experiment-status")
    expect(status).to_have_attribute("data-status", "running")
    heading = page.get_by_test_id("experiment-heading")
    expect(heading).to_have_text(re.compile(rf"^Experiment \d+: seed {SEED}, quick$"))
    experiment_id = int(re.findall(r"\d+", heading.inner_text())[0])
    stages = page.get_by_test_id("experiment-stages").locator("li")
    expect(stages.first).to_have_attribute("data-stage", "explore", timeout=EXPERIMENT_MS)
    screenshot(page, tmp_path, "exploring")

    page.reload()  # mid-way: the server's job goes on, and the page finds it again
    expect(heading).to_have_text(f"Experiment {experiment_id}: seed {SEED}, quick")
    expect(stages.first).to_have_attribute("data-stage", "explore")
    expect(page.get_by_test_id(f"open-experiment-{experiment_id}")).to_be_visible()
    expect(status).to_have_attribute("data-status", "done", timeout=EXPERIMENT_MS)
    screenshot(page, tmp_path, "done")

    experiment = rest.get(f"/api/experiments/{experiment_id}")
    assert experiment["status"] == "done"
    expect(stages).to_have_count(len(STAGES))
    for i, name in enumerate(STAGES):
        expect(stages.nth(i)).to_have_attribute("data-stage", name)
        expect(stages.nth(i)).to_have_attribute("data-ended", "")
    table = page.get_by_test_id("experiment-table1")
    expect(table).to_have_attribute("data-filled", "15")  # θ, H̄, C̄, R̄ and R̂ of 3 α
    rows = table.locator("tbody tr")
    expect(rows).to_have_count(3)
    for i, cells in enumerate(experiment["table1"]["rows"]):
        links = [f"model {experiment['model_ids'][i]}", f"policy {experiment['policy_ids'][i]}"]
        expect(rows.nth(i).locator("td")).to_have_text([*cells, *links])
    figure = page.get_by_test_id("experiment-fig3")
    expect(figure).to_have_attribute("data-policies", "4")  # π_E, π*0, π*1, π*2
    expect(figure).to_have_attribute("data-measured", "3")  # each π* at its own α
    expect(page.get_by_test_id("experiment-exploration")).to_contain_text("transitions explored")

    # What the page showed, from the empty experiment the start answered with to the full one:
    # stages, cells and lines only ever added (each page load starts from nothing).
    loads = shown_per_load(page, f"Experiment {experiment_id}: seed {SEED}, quick")
    print(f"shown per page load: {loads}")
    assert len(loads) == 2, loads
    assert loads[0][0] == [0, 0, 0, "running"], loads
    assert loads[1][-1] == [len(STAGES), 15, 4, "done"], loads
    for states in loads:
        for before, after in itertools.pairwise(states):
            assert all(a >= b for a, b in zip(after[:3], before[:3], strict=True)), loads

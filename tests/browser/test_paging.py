"""Paged lists in a real Chromium: the models table pages; the menus and policies span pages."""

from __future__ import annotations

import pytest
from playwright.sync_api import Page, expect

from tests.browser.conftest import Rest

pytestmark = [pytest.mark.slow, pytest.mark.timeout(300)]


def total(rest: Rest, path: str) -> int:
    return rest.get(f"{path}?limit=1")["total"]


def test_the_models_table_pages_and_the_menus_offer_every_model(
    page: Page, rest: Rest, explored_run: int
) -> None:
    page_size = rest.get("/api/models")["limit"]
    for i in range(max(0, page_size + 1 - total(rest, "/api/models"))):
        body = {"run_ids": [explored_run], "alpha": 0.5 + i / 10, "n_states": 4, "seeds": [0]}
        rest.post("/api/models", body)
    models = total(rest, "/api/models")
    assert page_size < models <= 2 * page_size

    page.goto("/#/models")
    rows = page.get_by_test_id("models-table").locator("tbody tr")
    pager = page.get_by_test_id("models-pager-range")
    expect(pager).to_have_text(f"models 1–{page_size} of {models}")
    expect(rows).to_have_count(page_size)
    expect(page.get_by_test_id("models-pager-newer")).to_be_disabled()
    page.get_by_test_id("models-pager-older").click()
    expect(pager).to_have_text(f"models {page_size + 1}–{models} of {models}")
    expect(rows).to_have_count(models - page_size)
    oldest = min(m["id"] for m in rest.get(f"/api/models?offset={page_size}")["items"])
    expect(page.get_by_test_id(f"open-model-{oldest}")).to_be_visible()
    expect(page.get_by_test_id("models-pager-older")).to_be_disabled()
    page.get_by_test_id("models-pager-newer").click()
    expect(pager).to_have_text(f"models 1–{page_size} of {models}")

    page.get_by_test_id("nav-data").click()  # its menu offers every model, and "(none)"
    expect(page.get_by_test_id("select-model").locator("option")).to_have_count(models + 1)
    page.get_by_test_id("nav-policies").click()
    policy_models = page.get_by_test_id("select-policy-model").locator("option")
    expect(policy_models).to_have_count(models)


def test_the_policies_view_lists_every_policy_past_one_page(page: Page, rest: Rest) -> None:
    page_size = rest.get("/api/policies")["limit"]
    for i in range(max(0, page_size + 1 - total(rest, "/api/policies"))):
        rest.post("/api/policies", {"kind": "threshold", "theta": 20 + i / 100})
    policies = total(rest, "/api/policies")
    assert policies > page_size
    oldest = rest.get(f"/api/policies?offset={policies - 1}")["items"][0]

    page.goto("/#/policies")
    rows = page.get_by_test_id("policies-table").locator("tbody tr")
    expect(rows).to_have_count(policies)
    expect(page.get_by_test_id("policies-table")).to_contain_text(oldest["label"])
    expect(page.get_by_test_id("select-eval-policy").locator("option")).to_have_count(policies)

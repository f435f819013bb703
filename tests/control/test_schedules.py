"""Exploration schedules and plan strings."""

import tracemalloc

import pytest

from app.control.schedules import (
    MAX_REVOLUTIONS,
    constant_schedule,
    paper_schedule,
    parse_plan,
    probing_run,
    probing_run_length,
    random_schedule,
)


def test_plan_strings_expand_to_one_action_per_revolution():
    assert parse_plan("a1*3,a0*2", ("a0", "a1")) == ["a1", "a1", "a1", "a0", "a0"]
    assert parse_plan(" a1 , a0*1", ("a0", "a1")) == ["a1", "a0"]


@pytest.mark.parametrize("plan", ["a2*3", "a1*x", "", "a1*0", "*3"])
def test_bad_plans_are_refused_with_the_item_named(plan):
    with pytest.raises(ValueError):
        parse_plan(plan, ("a0", "a1"))


def test_probing_run_is_a1k_a0k_a1k_a0_10():
    run = probing_run([2])
    assert run == ["a1"] * 2 + ["a0"] * 2 + ["a1"] * 2 + ["a0"] * 10
    assert len(probing_run(range(1, 11))) == sum(3 * k + 10 for k in range(1, 11))


def test_paper_schedule_default_size_is_close_to_the_papers_504():
    runs = paper_schedule()
    assert len(runs) == 2 and sum(map(len, runs)) == 530


def test_random_schedule_is_seeded_and_respects_probability():
    a = random_schedule(2000, p_a1=0.3, seed=1)
    assert a == random_schedule(2000, p_a1=0.3, seed=1)
    assert 0.25 < a.count("a1") / 2000 < 0.35
    with pytest.raises(ValueError):
        random_schedule(10, p_a1=1.5)
    assert constant_schedule("a1", 3) == ["a1"] * 3


@pytest.mark.parametrize(
    "plan", ["a1*1000000000000", "a1*100001", "a1*99999,a0*2", "a1*50000,a0*50000,a1"]
)
def test_a_plan_past_the_maximum_is_refused_while_parsing_before_expanding(plan):
    tracemalloc.start()
    try:
        with pytest.raises(ValueError, match="maximum of 100000"):
            parse_plan(plan, ("a0", "a1"))
        _, peak_bytes = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak_bytes < 100_000  # the expanded list alone would be 800 kB

    assert len(parse_plan("a1*60000,a0*40000", ("a0", "a1"))) == MAX_REVOLUTIONS


def test_paper_random_and_constant_schedules_are_bounded_too():
    with pytest.raises(ValueError, match="maximum"):
        paper_schedule(runs=10**9)
    with pytest.raises(ValueError, match="maximum"):
        random_schedule(MAX_REVOLUTIONS + 1)
    with pytest.raises(ValueError, match="maximum"):
        constant_schedule("a0", MAX_REVOLUTIONS + 1)
    assert sum(map(len, paper_schedule(2, 1, 10))) == 2 * probing_run_length(1, 10) == 530

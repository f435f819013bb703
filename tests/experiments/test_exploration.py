"""The study's exploration schemes on the simulated rig: the same revolutions for each, and the
optimistic scheme covering its states better than random actions do (over seeds)."""

import itertools

import numpy as np
import pytest

from app.control.exploration import OptimisticExplorer
from app.experiments.dataset import transitions_from_revolutions
from app.experiments.exploration import exploration_runs
from app.experiments.study_grid import Config
from app.learning.fit import MIN_COUNT
from app.learning.grounding import ground
from app.rig.simulate import sim_session
from app.vision.features import feature_columns

K_MAX = 4  # runs of 4 probes: 70 revolutions
SEEDS = range(6)


def explored(config: Config, seed: int, runs: int = 1, k_max: int = K_MAX):
    recorded = list(itertools.islice(exploration_runs(config, seed, k_max), runs))
    return transitions_from_revolutions(recorded, feature_columns(config.features))


def config(exploration: str, features=("h_bar",), grounding="kmeans", n_states=6) -> Config:
    return Config(features, grounding, n_states, 1, "model_based", exploration)


def test_every_scheme_gets_runs_of_the_probing_schedules_length():
    lengths = {
        scheme: [len(run) for run in itertools.islice(exploration_runs(config(scheme), 0, 3), 2)]
        for scheme in ("probing", "random", "optimistic")
    }
    assert lengths == {scheme: [48, 48] for scheme in lengths}  # Σ (3k + 10), k = 1…3


def test_random_actions_are_a1_half_the_time_and_repeat_for_a_seed():
    first, again, other = (explored(config("random"), s, runs=3) for s in (0, 0, 1))
    assert np.array_equal(first.action, again.action)
    assert not np.array_equal(first.action, other.action)
    assert 0.4 < first.action.mean() < 0.6


def test_the_optimistic_program_runs_on_the_control_loop_and_learns_across_runs():
    explorer = OptimisticExplorer(("h_bar",), n_states=4, seed=3, refit_revolutions=10)
    for run in range(2):
        revolutions = sim_session(seed=run).run(explorer.run(30, label=f"run {run}"))
        assert len(revolutions) == 30 and all(r.action in ("a0", "a1") for r in revolutions)
    # Every transition of both runs is the model's: the last one's when the loop asks what next.
    assert len(explorer.action) == 2 * 30
    assert explorer.grounding is not None and explorer.counts.sum() == len(explorer.action)
    assert explored(config("optimistic"), 5).action.tolist() == (
        explored(config("optimistic"), 5).action.tolist()
    )


def under_sampled(transitions, grounding) -> int:
    """State–action pairs of a grounding tried fewer than MIN_COUNT times in the data."""
    usable = transitions.usable()
    pairs = grounding.assign(transitions.start[usable]) * 2 + transitions.action[usable]
    return int((np.bincount(pairs, minlength=2 * grounding.n_states) < MIN_COUNT).sum())


@pytest.mark.slow
@pytest.mark.parametrize(
    "features, grounding, n_states, on_every_seed",
    [(("h_bar", "phase"), "kmeans", 10, True), (("h_bar", "prev_action"), "product", 20, False)],
)
def test_the_optimistic_scheme_leaves_fewer_pairs_under_sampled_than_random(
    features, grounding, n_states, on_every_seed
):
    """One run of 265 revolutions per scheme and seed; both judged in the same states (k-means
    of their pooled starts), so neither is judged in its own. Optimistic must leave fewer pairs
    below MIN_COUNT in total, on more seeds than it leaves more, and for the phase on each of
    the 6 seeds (a sign test's p = 1/64). The product grounding's 20 states hold some no scheme
    reaches in one run (high H̄ after a0, say), so there the margin is smaller."""
    columns = feature_columns(features)
    exact = columns.index("prev_action") if "prev_action" in columns else None
    counts = {"random": [], "optimistic": []}
    for seed in SEEDS:
        data = {
            s: explored(config(s, features, grounding, n_states), seed, k_max=10) for s in counts
        }
        starts = np.concatenate([d.start[d.usable()] for d in data.values()])
        states = ground(starts, n_states, grounding, seed=0, n_init=10, exact_column=exact)
        for scheme, transitions in data.items():
            counts[scheme].append(under_sampled(transitions, states))
    random, optimistic = np.array(counts["random"]), np.array(counts["optimistic"])
    print(f"pairs under-sampled per seed: random {random}, optimistic {optimistic}")
    assert optimistic.sum() < random.sum()
    assert (optimistic < random).sum() > (optimistic > random).sum()
    if on_every_seed:
        assert np.all(optimistic < random)

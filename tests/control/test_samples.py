"""The loop's recent timings: percentiles over a fixed window of the newest values."""

from app.control.samples import RecentSamples


def test_percentiles_cover_only_the_newest_values_once_the_window_wraps():
    samples = RecentSamples(capacity=100)
    for value in [50.0] * 100 + [1.0] * 99 + [2.0]:  # the slow values leave the window
        samples.append(value)
    assert samples.percentiles(50, 100) == [1.0, 2.0]


def test_percentiles_of_no_values_are_zero():
    assert RecentSamples().percentiles(50, 99) == [0.0, 0.0]

"""The diagnostics' rolling window (redelta_nodes.rolling_window) against numpy.percentile of
the same samples, over many interleavings of additions and queries."""

import math

import numpy as np
import pytest

from redelta_nodes.rolling_window import RollingWindow

QUANTILES = (0.0, 1.0, 37.5, 50.0, 99.0, 99.9, 100.0)


def expected(window):
    return np.percentile(window.values(), QUANTILES)


@pytest.mark.parametrize('size', [1, 2, 7, 500])
def test_the_percentiles_are_numpys_of_the_window_as_it_fills_and_wraps(size):
    rng = np.random.default_rng(size)
    window = RollingWindow(size)
    assert all(math.isnan(v) for v in window.percentiles(50.0, 99.0))
    for round_ in range(60):
        # bursts shorter and longer than the window, with repeated values (rounded samples)
        for _ in range(int(rng.integers(0, 3 * size + 2))):
            window.add(float(np.round(rng.exponential(1e-3), 5 if round_ % 3 else 9)))
        if not len(window):
            continue
        np.testing.assert_allclose(window.percentiles(*QUANTILES), expected(window),
                                   rtol=1e-12, atol=0)
    assert len(window) == min(window.count, size) and window.count > size


def test_a_query_per_sample_and_equal_values_everywhere():
    window = RollingWindow(5)
    for k in range(40):
        window.add(float(k % 3))
        np.testing.assert_allclose(window.percentiles(*QUANTILES), expected(window),
                                   rtol=1e-12, atol=0)
    np.testing.assert_array_equal(np.sort(window.values()), [0.0, 0.0, 1.0, 2.0, 2.0])


def test_a_non_finite_sample_falls_back_to_a_full_sort_and_recovers():
    window = RollingWindow(4)
    for value in (1.0, np.nan, 3.0, 2.0):
        window.add(value)
    window.percentiles(50.0)
    for value in (5.0, 6.0, 7.0, 8.0):    # the NaN leaves the window
        window.add(value)
        window.percentiles(50.0)
    assert window.percentiles(0.0, 50.0, 100.0) == (5.0, 6.5, 8.0)

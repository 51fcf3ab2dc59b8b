"""The loop-latency statistics (ROS-free): quantiles within one bin of the sample quantiles, exact max."""

from __future__ import annotations

import numpy as np
import pytest

from hadamard_contact_ros.lockstep.latency import LatencyStats, StepLatency


def test_quantiles_match_the_samples_within_one_bin():
    rng = np.random.default_rng(7)
    samples = np.concatenate([rng.gamma(4.0, 250_000.0, 20_000), rng.uniform(20e6, 90e6, 30)]).astype(np.int64)
    stats = LatencyStats(resolution_ns=1_000, range_ns=20_000_000)
    stats.extend(int(s) for s in samples)
    assert stats.count == len(samples)
    assert stats.max_ns == samples.max() and stats.min_ns == samples.min()
    assert stats.mean_ns == pytest.approx(samples.mean(), rel=1e-12)
    qs = (0.0, 0.1, 0.5, 0.9, 0.99, 0.999, 0.9995, 1.0)
    got = stats.quantiles_ns(qs)
    for q, g in zip(qs, got):
        ref = np.quantile(samples, q, method='inverted_cdf')
        assert ref <= g <= ref + 1_000, (q, g, ref)  # never below the sample, at most one bin above
        assert stats.quantile_ns(q) == g


def test_beyond_the_range_quantiles_are_exact():
    stats = LatencyStats(resolution_ns=10, range_ns=100)
    stats.extend([5, 15, 500, 700, 900])
    assert stats.quantile_ns(0.2) == 10
    assert stats.quantile_ns(0.6) == 500
    assert stats.quantile_ns(1.0) == 900
    assert stats.quantiles_ns((1.0, 0.2, 0.8)) == [900, 10, 700]


def test_empty_and_invalid():
    stats = LatencyStats()
    assert stats.quantile_ns(0.5) is None and stats.mean_ns is None
    assert stats.summary_ms() == {'count': 0, 'mean': None, 'median': None, 'p90': None, 'p99': None,
                                  'p99.9': None, 'max': None}
    with pytest.raises(ValueError):
        stats.add(-1)
    with pytest.raises(ValueError):
        stats.quantile_ns(1.5)
    with pytest.raises(ValueError):
        LatencyStats(resolution_ns=0)


def test_summary_in_milliseconds():
    stats = LatencyStats(resolution_ns=1_000)
    stats.extend([1_000_000, 2_000_000, 3_000_000, 4_000_000])
    s = stats.summary_ms()
    assert s['count'] == 4 and s['mean'] == 2.5 and s['max'] == 4.0
    assert s['median'] == pytest.approx(2.001)  # the upper edge of the median sample's 1 us bin
    assert s['p99'] == 4.0  # never beyond the maximum


def test_step_latency_counts_lag_in_steps_and_wall_time():
    lat = StepLatency()
    period = 1_000_000
    # State k published at k ms; answered in time (applied by step k) twice, one step late once.
    lat.add(0, 0, 0, 980_000)
    lat.add(1, 1, period, period + 990_000)
    lat.add(2, 3, 2 * period, 2 * period + 1_990_000)
    s = lat.summary()
    assert s['count'] == 3 and s['lag_steps'] == {'0': 2, '1': 1}
    assert s['max_ms'] == 1.99
    with pytest.raises(ValueError):
        lat.add(5, 4, 0, 1)

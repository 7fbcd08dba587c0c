"""The benchmarks run and report their figures (no speed assertions: machines are shared)."""

import math

from clipft.bench import RateProbe, measure_train


def test_train_benchmark_reports_both_rates():
    result = measure_train("clipft-tiny-p16-112", pairs=4, steps=1, warmup=0)
    assert result["model_only_pairs_per_s"] > 0 and result["pairs_per_s"] > 0


def test_rate_probe_excludes_the_first_update():
    probe = RateProbe()(total=10)
    assert math.isnan(probe.steady_rate())
    probe.times, probe.counts = [10.0, 12.0, 14.0], [5, 4, 6]
    assert probe.steady_rate() == 2.5

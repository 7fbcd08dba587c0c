"""``clipft bench``: speed benchmarks, each measuring a pipeline stage beside its own bounds.

Everything is measured in the same run on the same machine, so the ratios are meaningful even
on a shared, noisy machine; the absolute figures are not comparable across runs. One module per
benchmark (collect, train, eval, ppo, score); what they share is in ``common``.
"""

from clipft.bench.collect import BenchCollectConfig, bench_collect, measure_collect, measure_render_and_physics
from clipft.bench.common import RateProbe
from clipft.bench.eval import BenchEvalConfig, bench_eval, measure_eval, protocol_control_steps
from clipft.bench.ppo import BenchPpoConfig, bench_ppo, measure_ppo
from clipft.bench.score import BenchScoreConfig, bench_score, measure_score, synthetic_episode
from clipft.bench.train import BenchTrainConfig, bench_train, measure_train

BENCHMARKS = {
    "collect": (BenchCollectConfig, bench_collect),
    "train": (BenchTrainConfig, bench_train),
    "eval": (BenchEvalConfig, bench_eval),
    "ppo": (BenchPpoConfig, bench_ppo),
    "score": (BenchScoreConfig, bench_score),
}
"""{name: (config dataclass, function running it)} of ``clipft bench NAME``."""

__all__ = [
    "BENCHMARKS",
    "BenchCollectConfig",
    "BenchEvalConfig",
    "BenchPpoConfig",
    "BenchScoreConfig",
    "BenchTrainConfig",
    "RateProbe",
    "bench_collect",
    "bench_eval",
    "bench_ppo",
    "bench_score",
    "bench_train",
    "measure_collect",
    "measure_eval",
    "measure_ppo",
    "measure_render_and_physics",
    "measure_score",
    "measure_train",
    "protocol_control_steps",
    "synthetic_episode",
]

"""``clipft bench``: speed benchmarks, each measuring a pipeline stage beside its own bounds.

Everything is measured in the same run on the same machine, so the ratios are meaningful even
on a shared, noisy machine; the absolute figures are not comparable across runs. One module per
benchmark (collect, train, eval, ppo, score); what they share is in ``common``.
"""

from clipft.bench.collect import bench_collect_main, measure_collect, measure_render_and_physics
from clipft.bench.common import RateProbe
from clipft.bench.eval import bench_eval_main, measure_eval, protocol_control_steps
from clipft.bench.ppo import bench_ppo_main, measure_ppo
from clipft.bench.score import bench_score_main, measure_score, synthetic_episode
from clipft.bench.train import bench_train_main, measure_train

__all__ = [
    "RateProbe",
    "bench_collect_main",
    "bench_eval_main",
    "bench_ppo_main",
    "bench_score_main",
    "bench_train_main",
    "measure_collect",
    "measure_eval",
    "measure_ppo",
    "measure_render_and_physics",
    "measure_score",
    "measure_train",
    "protocol_control_steps",
    "synthetic_episode",
]

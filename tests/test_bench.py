"""The benchmarks run and report their figures (no speed assertions: machines are shared)."""

import math

import pytest

from clipft.bench import RateProbe, measure_train


def test_train_benchmark_reports_both_rates():
    result = measure_train("clipft-tiny-p16-112", pairs=4, steps=1, warmup=0)
    assert result["model_only_pairs_per_s"] > 0 and result["pairs_per_s"] > 0
    grouped = measure_train("clipft-tiny-p16-112", pairs=4, steps=1, warmup=0, group_size=4)
    assert grouped["pairs_per_step"] == 12 and grouped["pairs_per_s"] > 0  # 8 frames: 2 groups of 4, 6 pairs each


def test_rate_probe_excludes_the_first_update():
    probe = RateProbe()(total=10)
    assert math.isnan(probe.steady_rate())
    probe.times, probe.counts = [10.0, 12.0, 14.0], [5, 4, 6]
    assert probe.steady_rate() == 2.5


@pytest.mark.metaworld
def test_eval_benchmark_reports_the_closed_loop_and_both_bounds():
    from clipft.bench import measure_eval, protocol_control_steps

    result = measure_eval("clipft-tiny-p16-112", "drawer-open", trials=2, steps=3, repeats=2)
    for key in (
        "render_physics_steps_per_s",
        "encoder_only_images_per_s",
        "control_steps_per_s",
        "goal_oracle_steps_per_s",
        "reference_steps_per_s",
        "closed_loop_steps_per_s",
        "speedup_vs_reference",
        "cpu_speedup_vs_reference",
    ):
        assert result[key] > 0, key
    assert result["control_steps_per_s"] == result["reference_steps_per_s"]  # today's path, as before
    assert result["fast_path_view"] == {"crop": [], "size": 112} and len(result["repeat_speedups"]) == 2
    assert protocol_control_steps(100) == 100 * (4 * 1000 + 2 * 500)


@pytest.mark.metaworld
def test_eval_benchmark_writes_the_fast_path_figures(tmp_path):
    import json

    from clipft.bench import bench_eval_main

    path = tmp_path / "eval.json"
    assert (
        bench_eval_main(
            ["--architectures=clipft-tiny-p16-112", "--trials=1", "--steps=2", "--repeats=1", f"--json={path}"]
        )
        == 0
    )
    figures = json.loads(path.read_text())
    assert figures["architecture"] == "clipft-tiny-p16-112"
    assert figures["speedup_vs_reference"] == figures["architectures"][0]["speedup_vs_reference"] > 0
    assert figures["closed_loop_steps_per_s"] > 0 and figures["reference_steps_per_s"] > 0

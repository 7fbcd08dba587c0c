"""The benchmarks run and report their figures (no speed assertions: machines are shared)."""

import json
import math
from pathlib import Path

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

    from clipft.cli import main

    path = tmp_path / "eval.json"
    argv = ["--architectures=clipft-tiny-p16-112", "--trials=1", "--steps=2", "--repeats", "1", "--json", str(path)]
    assert main(["bench", "eval", *argv, "--image-crop=[56,28,224,196]"]) == 0
    figures = json.loads(path.read_text())
    assert figures["architectures"][0]["fast_path_view"] == {"crop": [56, 28, 224, 196], "size": 112}
    assert figures["architecture"] == "clipft-tiny-p16-112"
    assert figures["speedup_vs_reference"] == figures["architectures"][0]["speedup_vs_reference"] > 0
    assert figures["closed_loop_steps_per_s"] > 0 and figures["reference_steps_per_s"] > 0


def test_every_bench_parses_a_draccus_config_and_keeps_the_old_spellings():
    from clipft.bench import BENCHMARKS, BenchCollectConfig, BenchScoreConfig, BenchTrainConfig
    from clipft.cli import _COMMAND_OF, _parse_config

    for name, (config_class, run) in BENCHMARKS.items():
        assert _COMMAND_OF[config_class.__name__] == f"bench {name}" and callable(run)
        assert f"Example: clipft bench {name}" in config_class.__doc__
    assert _parse_config(BenchCollectConfig, ["--image-size", "64"]).image_size == 64
    assert _parse_config(BenchCollectConfig, ["--image_size=64", "--json", "out.json"]).json == Path("out.json")
    assert _parse_config(BenchTrainConfig, ["--group-sizes", "0,4"]).group_sizes == "0,4"
    assert _parse_config(BenchScoreConfig, ["--batch-size=8"]).batch_size == 8


def test_a_bench_bad_value_or_name_is_one_line_and_exit_2(capsys):
    from clipft.cli import main

    assert main(["bench", "collect", "--samples", "many"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--samples" in err, err
    assert main(["bench", "collect", "--sample=5"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "did you mean samples" in err, err
    assert main(["bench", "nope"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "collect, train, eval, ppo, score" in err, err


def test_write_figures_writes_indented_json_ending_in_a_newline_and_nothing_without_a_path(tmp_path):
    from clipft.bench.common import write_figures

    figures = [{"architecture": "tiny", "pairs_per_s": 1.5, "nested": {"b": [1, 2], "a": None}}]
    path = tmp_path / "figures.json"
    write_figures(figures, path)
    assert path.read_text() == json.dumps(figures, indent=2) + "\n"
    assert path.read_text().startswith('[\n  {\n    "architecture": "tiny",')
    write_figures(figures, None)
    assert sorted(tmp_path.iterdir()) == [path]


@pytest.mark.metaworld
def test_collect_benchmark_measures_a_view_collection(tmp_path):
    from clipft.bench import measure_collect, measure_render_and_physics

    view = {"view_size": 64, "view_crop": (56, 28, 224, 196)}
    bounds = measure_render_and_physics("drawer-open", 224, frames=3, steps=5, **view)
    assert bounds["render_only_frames_per_s"] > 0 and bounds["physics_only_steps_per_s"] > 0
    run = measure_collect("drawer-open", 224, 10, 1, tmp_path, **view)
    assert run["samples"] >= 10 and run["wall_samples_per_s"] > 0
    assert not any(tmp_path.iterdir())  # the benchmark's dataset is removed after the run

"""Config validation, YAML specs, flag parsing and CLI error paths (nothing written on error)."""

import dataclasses
import os
import subprocess
import sys
from pathlib import Path

import pytest

from clipft.cli import _normalise_flags, _parse_config, main
from clipft.collect.config import CollectConfig
from clipft.errors import ConfigError

REPO = Path(__file__).resolve().parents[1]


def test_defaults_validate(tmp_path):
    CollectConfig(output=str(tmp_path / "out")).validate()


@pytest.mark.parametrize(
    "change, message",
    [
        ({"samples": 0}, "--samples"),
        ({"samples": -5}, "positive"),
        ({"threshold": 0.0}, "--threshold"),
        ({"threshold": -0.01}, "> 0"),
        ({"image_size": 8}, "between 32 and 1024"),
        ({"image_size": 4096}, "between 32 and 1024"),
        ({"camera": "front"}, "corner4"),
        ({"workers": -1}, "--workers must be >= 0"),
        ({"shard": "2/2"}, "0 <= i < N"),
        ({"shard": "half"}, "i/N"),
        ({"episode_steps": 0}, "--episode-steps"),
        ({"task": "drawer-opne"}, "valid tasks"),
        ({"view_size": 16}, "--view-size must be 0 .* or between 32 and --image-size 224"),
        ({"view_size": 300}, "--view-size must be 0"),
        (
            {"view_size": 112, "view_crop": [0, 0, 300, 100]},
            r"--view-crop \[0, 0, 300, 100\] must be .* inside the 224-px",
        ),
        ({"view_size": 112, "view_crop": [60, 0, 50, 100]}, "left < right"),
        ({"view_size": 112, "view_crop": [0, 0, 100]}, "--view-crop"),
        ({"view_crop": [0, 0, 100, 100]}, "--view-crop needs --view-size"),
        ({"view_size": 112, "task": "box-rearrangement"}, "box-rearrangement render the whole camera image only"),
    ],
)
def test_bad_values_are_named_with_what_is_accepted(tmp_path, change, message):
    cfg = CollectConfig(output=str(tmp_path / "out"), **change)
    with pytest.raises(ValueError, match=message):
        cfg.validate()


def test_view_flags_parse_from_the_command_line():
    cfg = _parse_config(CollectConfig, ["--view-size", "112", "--view-crop", "[56,28,224,196]"])
    assert (cfg.view_size, cfg.view_crop, cfg.stored_size()) == (112, [56, 28, 224, 196], 112)
    assert CollectConfig().stored_size() == 224


def test_a_cards_reproduce_flags_rebuild_the_specs_rollouts():
    """The card's reproduce line carries a spec's non-default episode steps and behaviour knobs."""
    import shlex

    from clipft.collect.card import behaviour_flags

    spec = _parse_config(CollectConfig, [str(REPO / "datasets" / "rearrange.yaml")])
    recorded = dataclasses.asdict(spec)
    flags = behaviour_flags(recorded)
    assert "--episode-steps 30" in flags and "--behaviour.end-tolerance 0.03" in flags
    rebuilt = _parse_config(CollectConfig, shlex.split(flags))
    assert (rebuilt.episode_steps, rebuilt.behaviour) == (spec.episode_steps, spec.behaviour)
    assert behaviour_flags(dataclasses.asdict(CollectConfig())) == ""


def test_unwritable_output_is_an_error(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    with pytest.raises(ConfigError, match="not a folder"):
        CollectConfig(output=str(blocker / "datasets")).validate()


def test_every_dataset_spec_parses_and_validates():
    specs = sorted((REPO / "datasets").rglob("*.yaml"))
    assert len(specs) >= 1
    from clipft.eval.moves import MovesConfig

    kinds = []
    for spec in specs:
        first = spec.read_text().splitlines()[0]
        assert first.startswith("# Run: clipft collect"), spec
        kinds.append(MovesConfig if first.startswith("# Run: clipft collect-moves") else CollectConfig)
        cfg = _parse_config(kinds[-1], [str(spec)])
        cfg.validate()
    # the demo's move datasets, the six tasks' (training, held out, round 2), the twins' (training, held
    # out), the PPO reward model's
    assert kinds.count(MovesConfig) == 9
    six = _parse_config(CollectConfig, [str(REPO / "datasets" / "metaworld-6task.yaml")])
    assert len(six.tasks()) == 6 and six.samples * 6 >= 100_000


def test_flags_override_yaml_and_accept_dashes(tmp_path):
    spec = tmp_path / "spec.yaml"
    spec.write_text("task: drawer-open\nsamples: 10\n")
    cfg = _parse_config(
        CollectConfig, [str(spec), "--samples", "20", "--image-size", "64", "--resume", "--behaviour.action-noise=0.3"]
    )
    assert (cfg.task, cfg.samples, cfg.image_size, cfg.resume, cfg.behaviour.action_noise) == (
        "drawer-open",
        20,
        64,
        True,
        0.3,
    )


def test_bare_switch_before_another_flag():
    assert _normalise_flags(["--resume", "--task", "all"], {"resume"}) == ["--resume=true", "--task", "all"]
    assert _normalise_flags(["--resume", "false"], {"resume"}) == ["--resume", "false"]


def test_unknown_yaml_key_is_an_error(tmp_path, capsys):
    spec = tmp_path / "spec.yaml"
    spec.write_text("task: drawer-open\nsampels: 10\n")
    with pytest.raises((SystemExit, Exception)) as error:
        _parse_config(CollectConfig, [str(spec)])
    assert "sampels" in str(error.value) + capsys.readouterr().err


def test_cli_errors_exit_2_and_write_nothing(tmp_path, capsys):
    output = tmp_path / "out"
    assert main(["collect", "--task", "nope", "--output", str(output)]) == 2
    assert "valid tasks" in capsys.readouterr().err
    assert main(["collect", "--samples", "0", "--output", str(output)]) == 2
    assert main(["collect", "--threshold", "-1", "--output", str(output)]) == 2
    assert not output.exists()
    assert main(["frobnicate"]) == 2
    assert main(["--help"]) == 0
    assert "collect" in capsys.readouterr().out


def test_ctrl_c_outside_a_run_loop_is_a_message_and_exit_130(monkeypatch, capsys):
    import clipft.cli

    def interrupted(argv):
        raise KeyboardInterrupt

    monkeypatch.setitem(clipft.cli.COMMANDS, "train", interrupted)
    assert main(["train", "recipes/smoke.yaml"]) == 130
    error = capsys.readouterr().err
    assert "clipft train: interrupted" in error and "Traceback" not in error


def test_help_does_not_import_torch_or_mujoco():
    code = "import sys; from clipft.cli import main; main(['--help']); print(sorted(m for m in ('torch', 'mujoco', 'lerobot', 'metaworld') if m in sys.modules))"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=REPO)
    assert result.stdout.strip().splitlines()[-1] == "[]"


def test_collect_help_lists_the_flags(capsys):
    with pytest.raises(SystemExit):
        main(["collect", "--help"])
    out = capsys.readouterr().out
    for flag in (
        "--task",
        "--samples",
        "--output",
        "--threshold",
        "--image_size",
        "--camera",
        "--seed",
        "--workers",
        "--resume",
        "--t1",
        "--t2",
        "--shard",
        "--push_to_hub",
    ):
        assert flag in out


def test_missing_gl_backend_names_the_fix_and_writes_nothing(tmp_path):
    output = tmp_path / "out"
    environment = {**os.environ, "MUJOCO_GL": "no-such-backend"}
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "clipft.cli",
            "collect",
            "--task",
            "drawer-open",
            "--samples",
            "5",
            "--output",
            str(output),
        ],
        capture_output=True,
        text=True,
        cwd=REPO,
        env=environment,
    )
    assert result.returncode == 2
    assert "libegl1" in result.stderr and "MUJOCO_GL=egl" in result.stderr
    assert not output.exists()


def test_every_eval_suite_parses_and_validates(tmp_path, monkeypatch):
    from clipft.eval.config import EvalConfig

    suites = sorted((REPO / "eval").rglob("*.yaml"))
    assert [path.name for path in suites] == [
        "box-ceiling.yaml",
        "demo-box.yaml",
        "demo.yaml",
        "direction-one-axis.yaml",
        "direction-scalar.yaml",
        "direction.yaml",
        "paper-sim.yaml",
        "ppo-rewards-door-open-1200.yaml",
        "ppo-rewards-door-open.yaml",
        "ppo-rewards-drawer-open.yaml",
        "ppo-rewards-plate-slide-side.yaml",
        "ppo-rewards-window-open.yaml",
        "rearrange-sim.yaml",
        "robustness-twins-moves.yaml",
        "robustness-twins.yaml",
        "robustness.yaml",
        "survey-one-axis.yaml",
        "survey.yaml",
        "table4.yaml",
        "tiny-finetune.yaml",
        "tiny-graded.yaml",
        "tiny-wise.yaml",
    ]
    policy = tmp_path / "policy.zip"
    policy.write_bytes(b"")
    for suite in suites:
        assert suite.read_text().splitlines()[0].startswith("# Run: "), suite
        config = _parse_config(EvalConfig, [str(suite)])
        # a PPO column needs its trained policy on disk: stand one in for the suite check
        config.scorers = [
            dataclasses.replace(scorer, policy=str(policy)) if scorer.kind == "ppo" else scorer
            for scorer in config.scorers
        ]
        config.validate()
    table4 = _parse_config(EvalConfig, [str(REPO / "eval" / "table4.yaml")])
    assert [scorer.kind for scorer in table4.scorers] == ["ppo", "goal", "none", "clip"]
    monkeypatch.chdir(tmp_path)  # where no PPO run was trained
    with pytest.raises(ConfigError, match="policy"):
        table4.validate()
    with pytest.raises(ConfigError, match="i/N"):
        _parse_config(EvalConfig, [str(REPO / "eval" / "paper-sim.yaml"), "--shard=2/2"]).validate()
    demo = _parse_config(EvalConfig, [str(REPO / "eval" / "demo.yaml")])
    assert [scorer.kind for scorer in demo.scorers] == ["goal", "none", "clip", "clip", "noise"]
    assert [scorer.random_sign for scorer in demo.scorers[2:4]] == [None, True]  # the model, then its ablation


def test_demo_stages_are_valid_commands():
    from clipft.collect.config import CollectConfig
    from clipft.demo import DEMOS, spec_folders
    from clipft.eval.config import EvalConfig
    from clipft.train.config import TrainConfig

    folders = spec_folders()
    from clipft.eval.moves import MovesConfig

    classes = {"collect": CollectConfig, "collect-moves": MovesConfig, "train": TrainConfig, "eval": EvalConfig}
    commands = {}
    for task, (stages, outputs) in DEMOS.items():
        seen = []
        for _title, template in stages:
            command, *argv = [part.format(**folders) for part in template]
            config = _parse_config(classes[command], argv)
            assert config.resume, "every demo stage resumes, so a second `make demo` continues or reprints"
            output = config.output
            assert output.startswith(outputs + "/") or output == outputs, (task, command, output)
            seen.append(command)
        commands[task] = seen
    assert commands["box-rearrangement"] == ["collect", "collect", "train", "eval"]
    assert commands["drawer-open"] == ["collect", "collect", "collect-moves", "collect-moves", "train", "eval"]
    box = _parse_config(TrainConfig, [f"{folders['recipes']}/demo-box.yaml"])
    assert box.data.datasets == ["outputs/demo-box/box-rearrangement"]
    train = _parse_config(TrainConfig, [f"{folders['recipes']}/demo.yaml"])
    assert train.data.datasets == ["outputs/demo/drawer-open"]
    assert train.data.move_datasets == ["outputs/demo/moves/drawer-open"] and train.data.tie_pairs > 0
    for recipe in (box, train):
        assert recipe.threads == 1, "one torch thread: two demos train the same weights and print the same tables"
    evaluation = _parse_config(EvalConfig, [f"{folders['eval']}/demo-box.yaml"])
    assert [scorer.kind for scorer in evaluation.scorers] == ["goal", "none", "clip", "clip", "noise"]
    assert [scorer.random_sign for scorer in evaluation.scorers[2:4]] == [None, True]
    assert {scorer.model.pretrained for scorer in evaluation.scorers[2:4]} == {"local-dir:outputs/demo-box/run/export"}


def test_an_unknown_demo_is_one_line(capsys):
    assert main(["demo", "--task", "door-open"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["error: --task must be one of box-rearrangement, drawer-open, got 'door-open'"]


def test_every_subcommand_but_baseline_has_a_help_with_usage_and_an_example(capsys):
    import clipft.cli

    for command in clipft.cli.COMMANDS:
        if command == "baseline":
            continue
        if command == "bench":  # a list of benchmarks, not a config of its own
            assert main([command, "--help"]) == 0
        else:
            with pytest.raises(SystemExit) as exit_:
                main([command, "--help"])
            assert exit_.value.code == 0, command
        out = capsys.readouterr().out
        assert out.startswith(f"usage: clipft {command}"), (command, out[:80])
        assert "Example: clipft " in out, command
    assert "ArgumentParser" not in Path(clipft.cli.__file__).read_text()  # one parsing style


def test_bare_bench_help_lists_every_benchmark_with_its_example_and_exits_0(capsys):
    from clipft.bench import BENCHMARKS

    assert main(["bench", "--help"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: clipft bench {collect,train,eval,ppo,score} ")
    for name, (config_class, _run) in BENCHMARKS.items():
        summary = config_class.__doc__.strip().splitlines()[0]
        assert f"\n  {name:7s}  {summary}\n" in out, name
        assert f"Example: clipft bench {name} " in out, name
    assert main(["bench", "-h"]) == 0 and capsys.readouterr().out == out
    assert main(["bench"]) == 2  # no benchmark named: the same list, and a failing exit


def test_dataset_commands_take_their_folders_as_bare_words_and_flags_in_both_spellings():
    from clipft.collect.config import MergeConfig, RepairConfig
    from clipft.robots.calibrate import CalibrateConfig
    from clipft.train.config import PublishConfig

    for argv in (["d", "--check"], ["--check", "d"], ["--check=true", "d"], ["d", "--check", "true"]):
        cfg = _parse_config(RepairConfig, argv, positional="root")
        assert (cfg.root, cfg.check) == (Path("d"), True), argv
    assert _parse_config(RepairConfig, ["d", "--check", "false"], positional="root").check is False
    merge = _parse_config(MergeConfig, ["a", "b c", "--output", "out"], positional="sources")
    assert merge.sources == [Path("a"), Path("b c")] and merge.output == Path("out")
    publish = _parse_config(PublishConfig, ["--repo-id", "o/n", "run", "--dry-run"], positional="run")
    assert (publish.run, publish.repo_id, publish.dry_run, publish.private) == (Path("run"), "o/n", True, False)
    assert _parse_config(PublishConfig, ["run", "--repo_id=o/n"], positional="run").repo_id == "o/n"
    for argv in (["--image-size", "64", "--sim"], ["--image_size=64", "--sim=true"]):
        cfg = _parse_config(CalibrateConfig, argv)
        assert (cfg.image_size, cfg.sim, cfg.check) == (64, True, 0)

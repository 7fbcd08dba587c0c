"""Every training recipe parses into the typed config (counted), and bad keys or values are named."""

from pathlib import Path

import pytest

from clipft.cli import _parse_config
from clipft.errors import ConfigError
from clipft.models import ModelError
from clipft.train.config import TrainConfig

REPO = Path(__file__).resolve().parents[1]


def test_every_recipe_parses_and_validates():
    recipes = sorted(path for path in (REPO / "recipes").rglob("*.yaml") if "baselines" not in path.parts)
    assert [path.name for path in recipes] == [
        "demo-box.yaml",
        "demo.yaml",
        "multitask.yaml",
        "ppo-reward.yaml",
        "smoke.yaml",
        "tiny-box-finetune.yaml",
        "tiny-chair-away.yaml",
        "tiny-chair-moves.yaml",
        "tiny-multitask-graded.yaml",
        "tiny-multitask-round2.yaml",
        "tiny-multitask-view.yaml",
        "tiny-multitask-wise.yaml",
        "tiny-multitask.yaml",
        "tiny-rearrange-moves.yaml",
        "tiny-rearrange-randomised.yaml",
        "tiny-rearrange.yaml",
    ]
    for recipe in recipes:
        assert recipe.read_text().splitlines()[0].startswith("# Run: "), recipe
        config = _parse_config(TrainConfig, [str(recipe)])
        config.validate()
    paper = _parse_config(TrainConfig, [str(REPO / "recipes" / "multitask.yaml")])
    assert (paper.model.architecture, paper.model.pretrained, len(paper.data.datasets)) == (
        "ViT-B-32-quickgelu",
        "openai",
        6,
    )


def test_ppo_recipe_parses_into_the_papers_settings():
    from clipft.baseline.config import PPOConfig

    recipe = REPO / "recipes" / "baselines" / "ppo-multitask.yaml"
    assert recipe.read_text().splitlines()[0] == "# Run: clipft baseline ppo recipes/baselines/ppo-multitask.yaml"
    config = _parse_config(PPOConfig, [str(recipe)])
    config.validate()
    assert (config.episodes, config.gamma, config.clip_range, config.epochs) == (3000, 0.99, 0.2, 80)
    assert (config.critic_learning_rate, config.actor_learning_rate, config.hidden) == (3e-4, 1e-3, 128)
    assert (config.tasks, config.output) == ("all", "outputs/runs/ppo-multitask")
    assert [path.name for path in sorted((REPO / "recipes" / "baselines").glob("*.yaml"))] == ["ppo-multitask.yaml"]


def test_overrides_on_the_command_line():
    config = _parse_config(
        TrainConfig,
        [str(REPO / "recipes" / "smoke.yaml"), "--steps=11", "--model.lock-text", "--data.pair_margin=0.002"],
    )
    assert (config.steps, config.model.lock_text, config.data.pair_margin) == (11, True, 0.002)


def test_unknown_key_is_named(tmp_path, capsys):
    recipe = tmp_path / "bad.yaml"
    recipe.write_text("stepz: 3\n")
    with pytest.raises((SystemExit, Exception)) as error:
        _parse_config(TrainConfig, [str(recipe)])
    assert "stepz" in str(error.value) + capsys.readouterr().err


@pytest.mark.parametrize(
    "changes, error, message",
    [
        ({"steps": 0}, ConfigError, "steps must be >= 1"),
        ({"pairs_per_step": 10, "gradient_accumulation": 3}, ConfigError, "divisible"),
        ({"learning_rate": 0}, ConfigError, "learning_rate"),
    ],
)
def test_bad_values(changes, error, message):
    config = _parse_config(TrainConfig, [str(REPO / "recipes" / "smoke.yaml")])
    for key, value in changes.items():
        setattr(config, key, value)
    with pytest.raises(error, match=message):
        config.validate()


def test_unknown_architecture_lists_known_ones():
    config = _parse_config(TrainConfig, [str(REPO / "recipes" / "smoke.yaml"), "--model.architecture=ViT-Q-99"])
    with pytest.raises(ModelError, match="clipft-tiny-p16-112"):
        config.validate()


def test_tensorboard_needs_its_package():
    import importlib.util

    config = _parse_config(TrainConfig, [str(REPO / "recipes" / "smoke.yaml"), "--tensorboard"])
    if importlib.util.find_spec("tensorboard") is None:
        with pytest.raises(ConfigError, match="pip install tensorboard"):
            config.validate()
    else:
        config.validate()

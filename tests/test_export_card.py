"""Evaluations recorded in an exported model's card (what `clipft eval` does for clipft exports)."""

from clipft.train.export import attach_evaluation


def test_evaluations_replace_the_cards_evaluation_section(tmp_path):
    card = "# model\n\n## Held-out text accuracy\n\nA\n\n## Evaluation\n\nplaceholder\n\n## Training config\n\nyaml\n"
    (tmp_path / "README.md").write_text(card)
    attach_evaluation(
        tmp_path, "paper-sim", "### Success\n\n| Task | tiny |\n|---|---|\n| drawer-open | 1.00 |\n", "clipft eval x"
    )
    text = (tmp_path / "README.md").read_text()
    assert "placeholder" not in text and "#### Success" in text and "| drawer-open | 1.00 |" in text
    assert text.index("## Evaluation") < text.index("### paper-sim") < text.index("## Training config")
    attach_evaluation(tmp_path, "paper-sim", "### Success\n\n| drawer-open | 0.50 |\n", "clipft eval x")
    attach_evaluation(tmp_path, "demo", "### Success\n\n| drawer-open | 0.20 |\n", "clipft eval y")
    text = (tmp_path / "README.md").read_text()
    assert "1.00" not in text and "0.50" in text and "0.20" in text  # newest of each name, all names
    assert text.endswith("## Training config\n\nyaml\n")
    assert (tmp_path / "evaluations" / "demo.md").read_text().startswith("Command: `clipft eval y`")


def test_the_model_card_is_rendered_with_huggingface_hubs_card_tools(tmp_path):
    from types import SimpleNamespace

    from huggingface_hub import ModelCard

    from clipft.models import ModelConfig
    from clipft.train.config import DataConfig, TrainConfig
    from clipft.train.export import render_model_card

    cfg = TrainConfig(model=ModelConfig(architecture="clipft-tiny-p16-112"), data=DataConfig(datasets=["data/x"]))
    task = SimpleNamespace(name="drawer-open", t1="open a drawer", t2="close a drawer")
    text = render_model_card(
        cfg, {"vision_cfg": {"image_size": 112}}, [task], {"drawer-open": 0.875}, 1_500_000, tmp_path
    )
    card = ModelCard(text)
    assert card.data.library_name == "open_clip" and card.data.license == "apache-2.0"
    assert card.data.tags == ["clip", "clipft", "robotics", "metaworld"]
    assert "# clipft clipft-tiny-p16-112 fine-tuned on 1 task(s)" in card.text
    assert "| drawer-open | open a drawer | close a drawer |" in card.text and "| drawer-open | 0.875 |" in card.text
    assert f"local-dir:{tmp_path}" in card.text and "| input size | 112 x 112 (the whole camera image) |" in card.text
    assert "{{" not in text and "$" not in text.split("```yaml")[0] and text.endswith("```\n")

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

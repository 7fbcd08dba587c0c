"""docs/reference.md is what tools/reference.py generates from the config dataclasses and parsers."""

import importlib.util
from pathlib import Path

import pytest

REPOSITORY = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def reference():
    spec = importlib.util.spec_from_file_location("reference", REPOSITORY / "tools" / "reference.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def page(reference) -> str:
    return reference.render()


def test_the_reference_page_is_current(reference, page):
    assert (REPOSITORY / "docs" / "reference.md").read_text() == page, (
        "docs/reference.md is not current: run python tools/reference.py > docs/reference.md"
    )


def test_a_stale_page_fails_the_check(reference, page, tmp_path):
    current = tmp_path / "current.md"
    current.write_text(page)
    assert reference.check(current)
    stale = tmp_path / "stale.md"
    stale.write_text(page.replace("| `samples` | `int` | `4000` |", "| `samples` | `int` | `3000` |"))
    assert stale.read_text() != page and not reference.check(stale)
    assert not reference.check(tmp_path / "missing.md")


def test_every_command_and_its_options_are_listed(page):
    from clipft.cli import COMMANDS
    from clipft.eval.config import EvalConfig

    for command in COMMANDS:
        if command not in ("baseline", "bench"):
            assert f"## clipft {command}\n" in page, command
    assert "## clipft baseline ppo\n" in page
    for benchmark in ("collect", "train", "eval", "ppo", "score"):
        assert f"## clipft bench {benchmark}\n" in page
    for name in ("tasks", "trials", "controller.follow", "controller.signal_radius", "text_accuracy_datasets"):
        assert f"| `{name}` |" in page, name
    assert "| `controller.momentum` |" not in page
    assert len([line for line in page.splitlines() if line.startswith("| `controller.")]) == 3 * len(
        EvalConfig().controller.__dataclass_fields__
    )  # the controller's fields, under clipft eval, clipft collect-moves and clipft run
    for robot in ("clipft_sim_arm", "clipft_sim_base", "mycobot_280", "clipft_ee_arm", "clipft_diff_drive"):
        assert f"### `--robot.type={robot}`" in page

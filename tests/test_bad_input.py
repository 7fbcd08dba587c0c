"""Bad input gets one line: what was wrong and what is accepted, exit code 2, no traceback, nothing written."""

from __future__ import annotations

import pytest

from clipft.cli import main


def one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    errors = [line for line in err if line.startswith("error:")]
    assert len(errors) == 1, err
    assert not any("Traceback" in line for line in err), err
    return errors[0]


@pytest.mark.parametrize(
    "command",
    [["collect"], ["train"], ["eval"]],
)
def test_a_value_of_the_wrong_type_is_one_line(tmp_path, capsys, command):
    flag = {"collect": "--samples", "train": "--steps", "eval": "--trials"}[command[0]]
    output = tmp_path / "out"
    assert main([*command, flag, "abc", "--output", str(output)]) == 2
    line = one_line_error(capsys)
    assert f"{flag}: couldn't parse 'abc' into an int" in line and f"clipft {command[0]} --help" in line
    assert not output.exists()


@pytest.mark.parametrize("command", ["collect", "eval"])
def test_negative_workers_are_one_line(tmp_path, capsys, command):
    output = tmp_path / "out"
    assert main([command, "--workers", "-2", "--output", str(output)]) == 2
    assert "workers must be >= 0 (0: one per core), got -2" in one_line_error(capsys)
    assert not output.exists()


def test_a_view_crop_outside_the_camera_image_is_one_line(tmp_path, capsys):
    output = tmp_path / "out"
    argv = ["collect", "--view-size", "112", "--view-crop", "[0,0,230,100]", "--output", str(output)]
    assert main(argv) == 2
    assert "--view-crop [0, 0, 230, 100] must be [left, top, right, bottom] inside" in one_line_error(capsys)
    assert not output.exists()


def test_a_misspelled_yaml_key_names_the_key_and_the_closest_accepted(tmp_path, capsys):
    spec = tmp_path / "spec.yaml"
    spec.write_text("task: drawer-open\nsampels: 10\n")
    assert main(["collect", str(spec), "--output", str(tmp_path / "out")]) == 2
    line = one_line_error(capsys)
    assert "unknown key sampels" in line and "did you mean samples?" in line and "accepted keys: task" in line
    assert not (tmp_path / "out").exists()


def test_a_misspelled_nested_yaml_key_names_its_section(tmp_path, capsys):
    spec = tmp_path / "recipe.yaml"
    spec.write_text("data:\n  datasetz: [x]\n")
    assert main(["train", str(spec), "--output", str(tmp_path / "out")]) == 2
    line = one_line_error(capsys)
    assert "unknown key datasetz in data" in line and "did you mean datasets" in line


def test_a_file_that_is_not_yaml_says_where(tmp_path, capsys):
    spec = tmp_path / "broken.yaml"
    spec.write_text("task: [drawer-open\nsamples: 3\n")
    assert main(["collect", str(spec), "--output", str(tmp_path / "out")]) == 2
    line = one_line_error(capsys)
    assert f"config file {spec} is not valid YAML (line " in line and "options of `clipft collect`" in line
    assert not (tmp_path / "out").exists()


def test_a_misspelled_flag_is_one_line_not_the_usage(tmp_path, capsys):
    assert main(["collect", "--sampels", "3", "--output", str(tmp_path / "out")]) == 2
    line = one_line_error(capsys)
    assert "unknown option --sampels (did you mean samples?)" in line


def test_a_missing_config_file_is_one_line(tmp_path, capsys):
    assert main(["train", str(tmp_path / "nope.yaml")]) == 2
    assert "does not exist" in one_line_error(capsys)


def test_clipft_debug_shows_the_traceback(tmp_path, monkeypatch):
    from clipft.errors import ConfigError

    monkeypatch.setenv("CLIPFT_DEBUG", "1")
    with pytest.raises(ConfigError, match="couldn't parse"):
        main(["collect", "--samples", "abc", "--output", str(tmp_path / "out")])


@pytest.mark.parametrize(
    "argv, expected",
    [
        (["info"], "missing ROOT; `clipft info --help`"),
        (["info", "a", "b"], "one ROOT expected, got 2 (a b)"),
        (["merge", "a", "b"], "missing --output; `clipft merge --help`"),
        (["merge-eval", "--output", "x"], "missing SHARDS"),
        (["push", "d"], "missing --repo-id"),
        (["publish", "run"], "missing --repo-id"),
        (["repair", "d", "--chek"], "unknown option --chek (did you mean check?)"),
        (["calibrate", "--image-size", "abc"], "--image-size: couldn't parse 'abc' into an int"),
        (["goal", "--marker-id", "x"], "--marker-id: couldn't parse 'x' into an int"),
        (["demo", "--fast"], "unknown option --fast; `clipft demo --help`"),
    ],
)
def test_the_small_commands_answer_bad_input_in_one_line(tmp_path, capsys, argv, expected):
    assert main(argv) == 2
    assert expected in one_line_error(capsys)

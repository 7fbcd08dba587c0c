"""Write docs/reference.md, every option of every ``clipft`` command, from the code that parses them.

Every command is parsed by draccus and read from its config dataclass (field, type, default, the
field's docstring, nested configs as dotted names).

    python tools/reference.py > docs/reference.md   # regenerate
    python tools/reference.py --check               # exit 1 when docs/reference.md is not current
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import enum
import functools
import inspect
import re
import sys
import textwrap
import typing
from pathlib import Path

REPOSITORY = Path(__file__).resolve().parent.parent
REFERENCE = REPOSITORY / "docs" / "reference.md"


# ----------------------------------------------------------------------------- dataclass configs


@functools.cache
def docstrings_below(cls: type) -> dict[str, str]:
    """{field: the string literal right below it} of a class body, read with ``ast`` from its source."""
    try:
        body = ast.parse(textwrap.dedent(inspect.getsource(cls))).body[0].body
    except (OSError, TypeError):
        return {}
    found = {}
    for statement, following in zip(body, body[1:], strict=False):
        if (
            isinstance(statement, ast.AnnAssign)
            and isinstance(statement.target, ast.Name)
            and isinstance(following, ast.Expr)
            and isinstance(following.value, ast.Constant)
            and isinstance(following.value.value, str)
        ):
            found[statement.target.id] = following.value.value
    return found


def field_docstring(owner: type, name: str) -> str:
    """A field's docstring (or, failing that, its comment, as draccus' --help reads it), from the class
    in ``owner``'s MRO that defines the field."""
    from draccus.wrappers.docstring import get_attribute_docstring

    for cls in owner.__mro__:
        if name in getattr(cls, "__annotations__", {}):
            text = docstrings_below(cls).get(name)
            if text is None:
                comments = get_attribute_docstring(cls, name)
                text = comments.comment_inline or comments.comment_above
            return " ".join(text.split())
    return ""


def is_choice_type(kind) -> bool:
    """A draccus choice type (a LeRobot RobotConfig / TeleoperatorConfig: ``--robot.type=...``)."""
    return isinstance(kind, type) and hasattr(kind, "get_known_choices")


def type_name(kind) -> str:
    """A readable annotation: ``float``, ``list[float]``, ``Literal['a', 'b']``, ``int | None``."""
    if kind is type(None):
        return "None"
    if isinstance(kind, type) and not typing.get_args(kind):
        return kind.__name__
    return re.sub(r"\b(?:\w+\.)+(?=\w)", "", " ".join(repr(kind).split()))  # typing.Literal -> Literal


def value_text(value) -> str:
    """A default as a user would type it; dataclass instances show only what differs from their class."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        defaults = type(value)()
        changed = [
            f"{item.name}={getattr(value, item.name)!r}"
            for item in dataclasses.fields(value)
            if getattr(value, item.name) != getattr(defaults, item.name)
        ]
        return f"{type(value).__name__}({', '.join(changed)})"
    if isinstance(value, list | tuple) and any(dataclasses.is_dataclass(item) for item in value):
        return "[" + ", ".join(value_text(item) for item in value) + "]"
    if isinstance(value, enum.Enum):
        return repr(value.value)
    if isinstance(value, Path):
        return repr(str(value))
    return repr(value)


def cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def option_rows(config, prefix: str = "") -> list[list[str]]:
    """Rows (option, type, default, meaning) of a config instance, nested dataclasses as dotted names."""
    hints = typing.get_type_hints(type(config))
    rows = []
    for item in dataclasses.fields(config):
        kind, value, name = hints[item.name], getattr(config, item.name), prefix + item.name
        if dataclasses.is_dataclass(value) and not is_choice_type(kind):
            rows += option_rows(value, name + ".")
            continue
        default = value.type if is_choice_type(kind) and hasattr(value, "type") else value_text(value)
        if item.name in getattr(type(config), "required", ()):
            default = "required"
        shown_type = f"{type_name(kind)} (choice: --{name}.type)" if is_choice_type(kind) else type_name(kind)
        rows.append(
            [f"`{name}`", f"`{cell(shown_type)}`", f"`{cell(default)}`", cell(field_docstring(type(config), item.name))]
        )
    return rows


def table(rows: list[list[str]], header=("option", "type", "default", "meaning")) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return "\n".join(lines + ["| " + " | ".join(row) + " |" for row in rows])


def config_section(title: str, usage: str, config_class: type, level: str = "##") -> str:
    doc = " ".join((config_class.__doc__ or "").split("\n\n")[0].split())
    return f"{level} {title}\n\n{doc}\n\n`{usage}`\n\n{table(option_rows(config_class()))}\n"


# ----------------------------------------------------------------------------- the page


def choice_sections(module, base: type, flag: str, heading: str) -> list[str]:
    """A heading, then one section per draccus choice class of ``base`` defined in ``module``
    (clipft's LeRobot robot or teleoperator types: ``--<flag>.type=...``)."""
    sections = [heading]
    for value in vars(module).values():
        if isinstance(value, type) and issubclass(value, base) and value is not base:
            choice = base.get_choice_name(value)
            usage = f"--{flag}.type={choice} --{flag}.<option>=value"
            sections.append(config_section(f"`--{flag}.type={choice}`", usage, value, level="###"))
    return sections


def render() -> str:
    """The whole of docs/reference.md."""
    from lerobot.robots import RobotConfig
    from lerobot.teleoperators import TeleoperatorConfig

    from clipft import cli
    from clipft.baseline.config import PPOConfig
    from clipft.bench import BENCHMARKS
    from clipft.collect.config import CollectConfig, InfoConfig, MergeConfig, PushConfig, RepairConfig
    from clipft.eval.config import EvalConfig, MergeEvalConfig, ScorerConfig
    from clipft.eval.moves import MovesConfig
    from clipft.robots import config_robots, teleop
    from clipft.robots.calibrate import CalibrateConfig, GoalConfig
    from clipft.robots.record import RecordConfig
    from clipft.robots.run import RunConfig
    from clipft.score.config import ScoreConfig
    from clipft.train.config import PublishConfig, TrainConfig

    sections = [
        "# Command reference\n\n"
        "Generated by `python tools/reference.py > docs/reference.md` from the config dataclasses of\n"
        "`clipft`'s commands; `tests/test_reference.py` fails when this page is not current.\n"
        "Do not edit it by hand. A YAML config takes the same keys as the flags (nested ones as\n"
        "mappings); flags accept `--image-size 64` or `--image_size=64`, and switches may be bare.\n",
        config_section("clipft collect", "clipft collect [CONFIG.yaml] [--option=value ...]", CollectConfig),
        config_section("clipft collect-moves", "clipft collect-moves [CONFIG.yaml] [--option=value ...]", MovesConfig),
        config_section("clipft train", "clipft train [CONFIG.yaml] [--option=value ...]", TrainConfig),
        config_section("clipft eval", "clipft eval [SUITE.yaml] [--option=value ...]", EvalConfig),
        "### clipft eval: one column (an item of `scorers`)\n\n"
        + " ".join((ScorerConfig.__doc__ or "").split())
        + "\n\n"
        + table(option_rows(ScorerConfig()))
        + "\n",
        config_section("clipft baseline ppo", "clipft baseline ppo [CONFIG.yaml] [--option=value ...]", PPOConfig),
        config_section("clipft score", "clipft score SOURCE [CONFIG.yaml] [--option=value ...]", ScoreConfig),
        config_section("clipft run", "clipft run [CONFIG.yaml] [--option=value ...]", RunConfig),
        config_section("clipft record", "clipft record [CONFIG.yaml] [--option=value ...]", RecordConfig),
    ]
    sections += choice_sections(
        config_robots,
        RobotConfig,
        "robot",
        "## Robot types (`--robot.type=...` of clipft run and clipft record)\n\n"
        "clipft's own LeRobot robot types; any other installed LeRobot robot type works too, with its own options.\n",
    )
    sections += choice_sections(
        teleop,
        TeleoperatorConfig,
        "teleop",
        "## Teleoperator types (`--teleop.type=...` of clipft record)\n\n"
        "clipft's own; LeRobot's teleoperators (keyboard_rover, keyboard_ee, gamepad, ...) work too.\n",
    )
    for config_class, usage in (
        (MergeEvalConfig, "clipft merge-eval SHARDS [SHARDS ...] --output=DIR [--option=value ...]"),
        (PublishConfig, "clipft publish RUN --repo-id=ORG/NAME [--option=value ...]"),
        (MergeConfig, "clipft merge SOURCES [SOURCES ...] --output=DIR"),
        (PushConfig, "clipft push ROOT --repo-id=ORG/NAME [--option=value ...]"),
        (InfoConfig, "clipft info ROOT"),
        (RepairConfig, "clipft repair ROOT [--check]"),
        (CalibrateConfig, "clipft calibrate [CONFIG.yaml] [--option=value ...]"),
        (GoalConfig, "clipft goal [CONFIG.yaml] [--option=value ...]"),
    ):
        sections.append(config_section(f"clipft {cli._COMMAND_OF[config_class.__name__]}", usage, config_class))
    for name, (config_class, _) in BENCHMARKS.items():
        usage = f"clipft bench {name} [CONFIG.yaml] [--option=value ...]"
        sections.append(config_section(f"clipft {cli._COMMAND_OF[config_class.__name__]}", usage, config_class))
    from clipft.demo import DemoConfig

    sections.append(config_section("clipft demo", "clipft demo [--task=box-rearrangement|drawer-open]", DemoConfig))
    return "\n".join(sections)


def check(path: Path = REFERENCE) -> bool:
    """Whether ``path`` holds exactly what ``render()`` writes."""
    return path.is_file() and path.read_text() == render()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--check", action="store_true", help="compare with docs/reference.md instead of printing")
    args = parser.parse_args(argv)
    if args.check:
        if check():
            return 0
        print(f"{REFERENCE} is not current: run python tools/reference.py > docs/reference.md", file=sys.stderr)
        return 1
    sys.stdout.write(render())
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(REPOSITORY))
    sys.exit(main())

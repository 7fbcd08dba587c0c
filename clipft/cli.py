"""The ``clipft`` command: parses arguments and dispatches to library functions.

Heavy imports (torch, mujoco, lerobot) happen inside the handlers, so ``clipft --help`` is
instant. ``main(argv)`` takes a list so tests call it in-process.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from pathlib import Path

from clipft import __version__
from clipft.errors import ConfigError

USAGE = """usage: clipft <command> [CONFIG.yaml] [--flag value ...]

CLIP feature-based randomized control: collect data, fine-tune CLIP, evaluate.

commands:
  demo      the whole pipeline on a small default: collect, train the tiny model, evaluate (~15 min)
            e.g. clipft demo
                 clipft demo --task drawer-open
  collect   roll out MetaWorld tasks into thresholded (image, -distance) LeRobot datasets
            e.g. clipft collect --task window-open --samples 4000
                 clipft collect datasets/metaworld-6task.yaml --workers 2
                 clipft collect --robot.type=clipft_sim_base --teleop.type=keyboard_rover --task=chair-rearrangement
                 (with --robot/--teleop flags collect is clipft record)
  collect-moves  record the randomized controller's own moves (every control step of closed-loop trials)
            e.g. clipft collect-moves datasets/demo-moves.yaml
  train     contrastive fine-tune of an open_clip model on feature-difference/text pairs
            e.g. clipft train recipes/tiny-multitask.yaml
                 clipft train outputs/runs/tiny/config.yaml --resume
  eval      closed-loop success (paper Table 4) and text accuracy (Table 5) for several scorers
            e.g. clipft eval eval/paper-sim.yaml --trials=10
  baseline  train a baseline of the paper's tables: ppo (section 4.2, Table 2), a column for `clipft eval`
            e.g. clipft baseline ppo recipes/baselines/ppo-multitask.yaml
                 clipft baseline ppo outputs/runs/ppo-multitask/config.yaml --resume
  merge-eval  join the output folders of `clipft eval --shard i/N` runs into one evaluation
            e.g. clipft merge-eval eval-0 eval-1 --output outputs/eval/paper-sim
  publish   upload a run's exported model (open_clip Hub folder and model card)
            e.g. clipft publish outputs/runs/tiny --repo-id ORG/clipft-tiny --dry-run
  merge     merge datasets of one task (from --shard runs or interrupted workers) into one
            e.g. clipft merge part0/window-open part1/window-open --output all/window-open
  push      publish a collected dataset to the Hugging Face Hub
            e.g. clipft push outputs/datasets/window-open --repo-id ORG/clipft-window-open
  info      summarise a collected dataset (loaded with plain lerobot)
            e.g. clipft info outputs/datasets/window-open
  repair    check a dataset file by file; keep its intact episodes and rebuild its metadata
            e.g. clipft repair outputs/datasets/window-open --check
  run       one real-time trial of the controller on a LeRobot robot (a real arm or base, or a simulated twin)
            e.g. clipft run --robot.type=clipft_sim_base --task=chair-rearrangement --realtime=false
                 clipft run --robot.type=mycobot_280 --robot.port=/dev/ttyUSB0 --task=box-rearrangement --goal-file=goal.json
  record    teleoperated episodes of a LeRobot robot into the dataset schema of collect
            e.g. clipft record --robot.type=mycobot_280 --teleop.type=keyboard_ee --task=box-rearrangement --goal-file=goal.json
  calibrate the camera's pose from reference markers (for object positions from fiducial markers)
            e.g. clipft calibrate --image photo.png --intrinsics camera.json --references markers.yaml
  goal      capture the object's goal position from its marker (place the object there first)
            e.g. clipft goal --image at-goal.png --marker-id 0 --marker-height 0.05
  bench     measure speed: collect (samples/s beside render-only and physics-only rates),
            train (pairs/s beside the model-only forward+backward rate),
            eval (closed-loop control steps/s beside render+physics-only and encoder-only rates),
            ppo (PPO training environment steps/s beside the physics-only rate)
            score (scoring frames/s beside the encoder-only rate)
            e.g. clipft bench collect; clipft bench train; clipft bench eval; clipft bench ppo; clipft bench score
  score     a model as a progress signal: per-frame R1 - R2 and progress of a dataset, video or folder of frames
            e.g. clipft score outputs/demo/heldout/drawer-open --model.pretrained=local-dir:outputs/demo/run/export
                 clipft score episode.mp4 --task drawer-open --model.pretrained=local-dir:RUN/export --output outputs/score/x

Run `clipft <command> --help` for the options of a command.
"""


def _boolean_fields(config_class, prefix: str = "") -> set[str]:
    """Dotted names of the bool fields of a config dataclass (nested ones included)."""
    import dataclasses
    import typing

    names = set()
    for name, hint in typing.get_type_hints(config_class).items():
        if hint is bool:
            names.add(prefix + name)
        elif dataclasses.is_dataclass(hint):
            names |= _boolean_fields(hint, f"{prefix}{name}.")
    return names


def _normalise_flags(argv: list[str], switches: set[str] = frozenset()) -> list[str]:
    """Accept ``--image-size 64`` as well as draccus's ``--image_size=64``, and bare ``--resume``."""
    result = []
    for position, argument in enumerate(argv):
        if argument.startswith("--") and len(argument) > 2:
            name, separator, value = argument[2:].partition("=")
            name = name.replace("-", "_")
            following = argv[position + 1] if position + 1 < len(argv) else "--"
            if name in switches and not separator and following.startswith("--"):
                separator, value = "=", "true"
            argument = "--" + name + separator + value
        result.append(argument)
    return result


def _field_names(config_class) -> list[str]:
    import dataclasses

    return [field.name for field in dataclasses.fields(config_class)]


def _close_matches(name: str, names: list[str]) -> str:
    import difflib

    matches = difflib.get_close_matches(name, names, n=2)
    return f" (did you mean {' or '.join(matches)}?)" if matches else ""


def _check_flags(config_class, argv: list[str], command: str) -> None:
    """An unknown option is one line naming it and the closest accepted ones (argparse would print
    the whole usage, draccus a traceback)."""
    names = _field_names(config_class)
    for argument in argv:
        if argument.startswith("--") and argument not in ("--help", "-h"):
            name = argument[2:].partition("=")[0].split(".")[0]
            if name not in names:
                raise ConfigError(
                    f"unknown option --{name.replace('_', '-')}{_close_matches(name, names)}; "
                    f"`clipft {command} --help` lists the accepted options"
                )


_BOOLEAN_WORDS = {"true", "false", "yes", "no", "on", "off", "1", "0"}


def _is_list(config_class, name: str) -> bool:
    import typing

    return typing.get_origin(typing.get_type_hints(config_class)[name]) is list


def _bare_words_as_flags(config_class, argv: list[str], positional: str) -> list[str]:
    """``clipft info ROOT`` and ``clipft merge A B --output C``: the bare words (those that are no
    flag's value) become ``--root=ROOT`` or ``--sources=["A", "B"]`` (a list field takes them all)."""
    import json

    switches = _boolean_fields(config_class)
    words, flags = [], []
    position = 0
    while position < len(argv):
        argument = argv[position]
        following = argv[position + 1] if position + 1 < len(argv) else None
        if not argument.startswith("-") or argument == "-":
            words.append(argument)
        elif "=" in argument or argument in ("-h", "--help") or following is None:
            flags.append(argument)
        elif argument[2:].replace("-", "_") in switches:  # a bare switch, unless true/false follows
            if following.lower() in _BOOLEAN_WORDS:
                flags += [argument, following]
                position += 1
            else:
                flags.append(argument + "=true")
        elif following.startswith("--"):
            flags.append(argument)
        else:
            flags += [argument, following]
            position += 1
        position += 1
    if not words:
        return flags
    many = _is_list(config_class, positional)
    if not many and len(words) > 1:
        command = _COMMAND_OF[config_class.__name__]
        raise ConfigError(
            f"one {positional.upper()} expected, got {len(words)} ({' '.join(words)}); see `clipft {command} --help`"
        )
    return [f"--{positional}={json.dumps(words) if many else words[0]}", *flags]


def _parse_config(config_class, argv: list[str], positional: str | None = None):
    """Parse an optional leading YAML path plus flags into a typed config (draccus).

    With ``positional`` (a field name) the bare words fill that field instead (``clipft info
    ROOT``). Whatever draccus refuses (a value of the wrong type, an unknown key, a file that is
    not YAML, a required option left out) becomes a ConfigError: one line naming the option or
    key and what is accepted.
    """
    import draccus
    from draccus.utils import DecodingError, ParsingError

    command = _COMMAND_OF.get(config_class.__name__, "COMMAND")
    config_path = None
    if positional is not None:
        argv = _bare_words_as_flags(config_class, argv, positional)
        word = positional.upper()
        prog = (
            f"clipft {command} {word} [{word} ...]"
            if _is_list(config_class, positional)
            else f"clipft {command} {word}"
        )
    else:
        prog = f"clipft {command} [CONFIG.yaml]" if _field_names(config_class) else f"clipft {command}"
        if argv and not argv[0].startswith("-"):
            config_path = argv[0]
            argv = argv[1:]
            if not Path(config_path).is_file():
                raise ConfigError(f"config file {config_path!r} does not exist; give a YAML file of `clipft {command}`")
    argv = _normalise_flags(argv, _boolean_fields(config_class))
    _check_flags(config_class, argv, command)
    try:
        config = _parse_quietly(draccus, config_class, config_path, argv, prog, command)
    except DecodingError as error:
        where = ".".join(error.key_path)
        message = str(error.message)
        if message.startswith("The fields"):
            unknown = message.split("`")[1] if "`" in message else message
            nested = _nested_class(config_class, list(error.key_path))
            accepted = _field_names(nested) if nested else []
            first = unknown.split(",")[0].strip().strip("`")
            raise ConfigError(
                f"{config_path or 'config'}: unknown key {unknown}{' in ' + where if where else ''}"
                f"{_close_matches(first, accepted)}; accepted keys: {', '.join(accepted)}"
            ) from None
        source = f"--{where.replace('_', '-')}" if where else (config_path or "config")
        raise ConfigError(f"{source}: {message[:1].lower() + message[1:]}; see `clipft {command} --help`") from None
    except ParsingError as error:
        cause = error.__cause__
        detail = str(cause).replace("\n", " ").split("  ")[0] if cause is not None else str(error)
        mark = getattr(cause, "problem_mark", None)
        position = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
        problem = getattr(cause, "problem", None) or detail
        raise ConfigError(
            f"config file {config_path} is not valid YAML ({position}{problem}); "
            f"it must be a mapping of the options of `clipft {command}`"
        ) from None
    missing = [name for name in getattr(config_class, "required", ()) if getattr(config, name) in (None, [])]
    if missing:
        named = [name.upper() if name == positional else "--" + name.replace("_", "-") for name in missing]
        raise ConfigError(f"missing {' and '.join(named)}; `clipft {command} --help` shows the usage and an example")
    return config


def _parse_quietly(draccus, config_class, config_path, argv: list[str], prog: str, command: str):
    """``draccus.parse``, with argparse's refusals (a flag's value outside its choices) as one ConfigError
    line instead of the whole usage and an exit; ``--help`` and draccus' own messages pass through."""
    import contextlib
    import io

    captured = io.StringIO()
    try:
        with contextlib.redirect_stderr(captured):
            config = draccus.parse(config_class=config_class, config_path=config_path, args=argv, prog=prog)
    except SystemExit as exit:
        lines = [line for line in captured.getvalue().splitlines() if ": error: " in line]
        if exit.code in (0, None) or not lines:
            sys.stderr.write(captured.getvalue())
            raise
        message = lines[-1].split(": error: ", 1)[1]
        raise ConfigError(f"{message}; see `clipft {command} --help`") from None
    except BaseException:
        sys.stderr.write(captured.getvalue())
        raise
    sys.stderr.write(captured.getvalue())
    return config


def _nested_class(config_class, path: list[str]):
    """The dataclass at ``path`` inside ``config_class`` (None when the path leaves dataclasses)."""
    import dataclasses
    import typing

    current = config_class
    for name in path:
        hint = typing.get_type_hints(current).get(name)
        if hint is None or not dataclasses.is_dataclass(hint):
            return None
        current = hint
    return current


_COMMAND_OF = {
    "CollectConfig": "collect",
    "TrainConfig": "train",
    "EvalConfig": "eval",
    "PPOConfig": "baseline ppo",
    "RunConfig": "run",
    "RecordConfig": "record",
    "ScoreConfig": "score",
    "MovesConfig": "collect-moves",
    "DemoConfig": "demo",
    "MergeEvalConfig": "merge-eval",
    "PublishConfig": "publish",
    "MergeConfig": "merge",
    "PushConfig": "push",
    "InfoConfig": "info",
    "RepairConfig": "repair",
    "CalibrateConfig": "calibrate",
    "GoalConfig": "goal",
    "BenchCollectConfig": "bench collect",
    "BenchTrainConfig": "bench train",
    "BenchEvalConfig": "bench eval",
    "BenchPpoConfig": "bench ppo",
    "BenchScoreConfig": "bench score",
}


def _collect(argv: list[str]) -> int:
    if any(arg.startswith(("--robot.", "--robot=", "--teleop.", "--teleop=")) for arg in argv):
        return _record(argv)  # a LeRobot robot and teleoperator instead of the simulator: clipft record
    from clipft.collect.config import CollectConfig

    cfg = _parse_config(CollectConfig, argv)
    from clipft.collect.collector import collect
    from clipft.collect.dataset import repo_id_for

    results = collect(cfg)
    complete = all(result.complete for result in results)
    for result in results:
        state = "complete" if result.complete else "INTERRUPTED (continue with --resume)"
        print(f"{result.task}: {result.samples} samples in {result.episodes} episodes at {result.root} [{state}]")
        print(
            f"  load: LeRobotDataset('{repo_id_for(result.task)}', root='{result.root}'); card: {result.root / 'README.md'}"
        )
    return 0 if complete else 130


def _collect_moves(argv: list[str]) -> int:
    from clipft.eval.moves import MovesConfig

    cfg = _parse_config(MovesConfig, argv)
    from clipft.eval.moves import collect_moves

    results = collect_moves(cfg)
    for task, root, episodes, complete in results:
        state = "complete" if complete else "INTERRUPTED (continue with --resume)"
        print(f"{task}: {episodes} trials of controller moves in {root} ({state})")
    return 0 if results and all(complete for *_, complete in results) else 130


def _train(argv: list[str]) -> int:
    from clipft.train.config import TrainConfig

    cfg = _parse_config(TrainConfig, argv)
    from clipft.train.trainer import train

    result = train(cfg)
    accuracy = ", ".join(f"{name} {value:.3f}" for name, value in result.accuracy.items())
    if result.complete:
        print(f"trained {result.step} steps in {result.run}; held-out text accuracy: {accuracy or 'not measured'}")
        print(f"  open_clip: create_model_and_transforms('local-dir:{result.export}')")
        return 0
    print(
        f"stopped at step {result.step}; checkpoint saved. Continue: clipft train {result.run / 'config.yaml'} --resume"
    )
    return 130


def _eval(argv: list[str]) -> int:
    from clipft.eval.config import EvalConfig

    cfg = _parse_config(EvalConfig, argv)
    from clipft.eval.evaluate import evaluate

    results = evaluate(cfg)
    print((Path(cfg.output) / "table.md").read_text())
    print(f"outputs in {cfg.output}: table.md, results.json, results.csv, episodes.jsonl, plots")
    if not results["complete"]:
        print(
            f"interrupted: finished trials are kept; complete with clipft eval {Path(cfg.output) / 'config.yaml'} --resume"
        )
        return 130
    return 0


def _baseline(argv: list[str]) -> int:
    if not argv or argv[0] in ("-h", "--help"):
        print("usage: clipft baseline ppo [CONFIG.yaml] [--flag value ...]   (clipft baseline ppo --help)")
        return 0 if argv else 2
    if argv[0] != "ppo":
        raise SystemExit(f"error: unknown baseline {argv[0]!r}; available: ppo")
    from clipft.baseline.config import PPOConfig

    cfg = _parse_config(PPOConfig, argv[1:])
    from clipft.baseline.ppo import train_ppo

    result = train_ppo(cfg)
    if result.complete:
        print(
            f"trained {result.episodes} episodes ({result.timesteps} steps) in {result.run}; "
            f"success over the last 100 training episodes {result.success:.2f}"
        )
        print(f"  policy: {result.policy} (eval column: {{name: PPO, kind: ppo, policy: {result.policy}}})")
        return 0
    print(
        f"stopped at episode {result.episodes}; checkpoint saved. "
        f"Continue: clipft baseline ppo {result.run / 'config.yaml'} --resume"
    )
    return 130


def _demo(argv: list[str]) -> int:
    from clipft.demo import DemoConfig, run_demo

    return run_demo(main, _parse_config(DemoConfig, argv))


def _merge_eval(argv: list[str]) -> int:
    from clipft.eval.config import MergeEvalConfig

    cfg = _parse_config(MergeEvalConfig, argv, positional="shards")
    from clipft.eval.evaluate import merge_evaluations

    results = merge_evaluations(cfg.shards, cfg.output)
    print((cfg.output / "table.md").read_text())
    if not results["complete"]:
        print(f"note: {results['missing_trials']} trials of the suite are in none of the shards")
    print(f"merged {len(cfg.shards)} shards into {cfg.output}")
    return 0


def _publish(argv: list[str]) -> int:
    from clipft.train.config import PublishConfig

    cfg = _parse_config(PublishConfig, argv, positional="run")
    from clipft.train.export import publish

    files = publish(cfg.run, cfg.repo_id, dry_run=cfg.dry_run, private=cfg.private)
    verb = "would upload" if cfg.dry_run else "uploaded"
    print(f"{verb} {len(files)} files to https://huggingface.co/{cfg.repo_id}:")
    for name in files:
        print(f"  {name}")
    return 0


def _merge(argv: list[str]) -> int:
    from clipft.collect.config import MergeConfig

    args = _parse_config(MergeConfig, argv, positional="sources")
    from clipft.collect.card import write_card
    from clipft.collect.dataset import DatasetMeta, repo_id_for
    from clipft.collect.merge import merge_datasets
    from clipft.collect.resume import stored_rollouts

    if args.output.exists():
        raise SystemExit(f"error: {args.output} already exists; merge into a new folder")
    metas = [DatasetMeta.read(source) for source in args.sources]
    merge_datasets(
        args.sources,
        args.output,
        repo_id_for(metas[0].task),
        samples_target=sum(meta.samples_target for meta in metas),
    )
    samples, episodes = stored_rollouts(args.output)
    write_card(args.output, DatasetMeta.read(args.output), samples, len(episodes))
    print(f"merged {len(args.sources)} datasets: {samples} samples in {len(episodes)} episodes at {args.output}")
    return 0


def _push(argv: list[str]) -> int:
    from clipft.collect.config import PushConfig

    args = _parse_config(PushConfig, argv, positional="root")
    from clipft.collect.publish import push_dataset

    push_dataset(args.root, args.repo_id, private=args.private)
    print(f"pushed {args.root} to https://huggingface.co/datasets/{args.repo_id}")
    return 0


def _info(argv: list[str]) -> int:
    from clipft.collect.config import InfoConfig

    args = _parse_config(InfoConfig, argv, positional="root")
    from clipft.collect.card import summarise

    print(summarise(args.root))
    return 0


def _repair(argv: list[str]) -> int:
    from clipft.collect.config import RepairConfig

    args = _parse_config(RepairConfig, argv, positional="root")
    from clipft.collect.integrity import inspect_dataset, repair_dataset

    if not (args.root / "meta").is_dir():
        raise ConfigError(f"{args.root} is not a dataset folder (no meta/); give OUTPUT/<task> of `clipft collect`")
    inspection = inspect_dataset(args.root)
    if inspection.ok:
        print(f"{args.root}: intact, {inspection.kept_episodes} episodes, {inspection.kept_frames} samples")
        return 0
    for problem in inspection.problems:
        print(f"{args.root}: {problem}")
    if args.check:
        print(f"repair with `clipft repair {args.root}` (keeps {inspection.kept_episodes} episodes)")
        return 1
    if inspection.kept_episodes == 0:
        raise ConfigError(f"{args.root}: no episode is intact; remove it and collect it again")
    repair = repair_dataset(args.root)
    print(
        f"repaired {args.root}: kept {repair.kept_episodes} episodes, {repair.kept_frames} samples; "
        f"dropped {repair.dropped_episodes} episode(s); rewrote or removed {', '.join(repair.removed) or 'meta/info.json'}"
    )
    return 0


def _bench_usage(benchmarks: dict) -> str:
    """``clipft bench --help``: every benchmark with the first line of its config's docstring and its example."""
    lines = [
        f"usage: clipft bench {{{','.join(benchmarks)}}} [CONFIG.yaml] [--option=value ...]",
        "",
        "benchmarks (`clipft bench NAME --help` for the options of one):",
    ]
    width = max(map(len, benchmarks))
    for name, (config_class, _run) in benchmarks.items():
        doc = [line.strip() for line in config_class.__doc__.strip().splitlines()]
        lines.append(f"  {name:{width}s}  {doc[0]}")
        lines += [f"  {'':{width}s}  {line}" for line in doc if line.startswith("Example: ")]
    return "\n".join(lines)


def _bench(argv: list[str]) -> int:
    from clipft.bench import BENCHMARKS

    if not argv or argv[0] in ("-h", "--help"):
        print(_bench_usage(BENCHMARKS))
        return 0 if argv else 2
    if argv[0] not in BENCHMARKS:
        raise ConfigError(f"unknown benchmark {argv[0]!r}; accepted: {', '.join(BENCHMARKS)}")
    config_class, run = BENCHMARKS[argv[0]]
    return run(_parse_config(config_class, argv[1:]))


def _score(argv: list[str]) -> int:
    if argv and not argv[0].startswith("-") and not argv[0].endswith((".yaml", ".yml")):
        argv = [f"--source={argv[0]}", *argv[1:]]  # SOURCE is positional; a leading YAML file is a config
    from clipft.score.config import ScoreConfig

    cfg = _parse_config(ScoreConfig, argv)
    from clipft.score.command import score
    from clipft.score.sources import SourceError

    try:
        result = score(cfg)
    except SourceError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    summary = result.summary
    correlation = summary["value_order_correlation"]
    print(
        f"scored {summary['frames']} frames in {summary['episodes']} episodes of {cfg.source} "
        f"({summary['frames_per_s']:.0f} frames/s); texts ({summary['texts_from']}): {summary['t1']!r} / {summary['t2']!r}"
    )
    print(
        f"  value-order correlation (Spearman of progress with {summary['correlated_with']}, mean over "
        f"{summary['episodes_correlated']} episodes): {'n/a' if correlation is None else f'{correlation:.3f}'}; "
        f"flip agreement {summary['flip_agreement']:.3f}"
    )
    print(f"  {result.output}/scores.csv, summary.json, progress_<episode>.png")
    return 0


def _run(argv: list[str]) -> int:
    from lerobot.utils.import_utils import register_third_party_plugins

    register_third_party_plugins()  # robot types of installed LeRobot plugins
    from clipft.errors import FiducialError
    from clipft.robots.run import RunConfig, run_robot
    from clipft.robots.safety import LostFrame

    cfg = _parse_config(RunConfig, argv)
    try:
        record = run_robot(cfg)
    except (ImportError, OSError, FiducialError, LostFrame) as error:  # ConnectionError is an OSError
        print(f"error: {error} (a connected robot was sent its zero command and disconnected)", file=sys.stderr)
        return 2
    outcome = "success" if record["success_any"] else "no success"
    step = record["first_success_step"]
    print(
        f"{record['task']} on {record['robot']} with {record['scorer']}: {outcome}"
        f"{f' at step {step}' if step is not None else ''}; distance {record['initial_distance']:.3f} -> "
        f"{record['final_distance']:.3f} m in {record['steps']} steps; {cfg.output}/trial.json, distance.png"
    )
    return 0


def _record(argv: list[str]) -> int:
    from lerobot.utils.import_utils import register_third_party_plugins

    register_third_party_plugins()
    from clipft.errors import FiducialError
    from clipft.robots.record import RecordConfig, record
    from clipft.robots.safety import LostFrame

    cfg = _parse_config(RecordConfig, argv)
    try:
        result = record(cfg)
    except (ImportError, OSError, FiducialError, LostFrame) as error:
        print(f"error: {error} (finished episodes are kept; a connected robot was stopped)", file=sys.stderr)
        return 2
    state = "complete" if result["complete"] else "INTERRUPTED (continue with --resume)"
    print(f"{cfg.task}: {result['samples']} samples in {result['episodes']} episodes at {result['root']} [{state}]")
    return 0 if result["complete"] else 130


def _calibrate(argv: list[str]) -> int:
    from clipft.robots.calibrate import CalibrateConfig, calibrate_command

    return calibrate_command(_parse_config(CalibrateConfig, argv))


def _goal(argv: list[str]) -> int:
    from clipft.robots.calibrate import GoalConfig, goal_command

    return goal_command(_parse_config(GoalConfig, argv))


COMMANDS: dict[str, Callable[[list[str]], int]] = {
    "demo": _demo,
    "collect": _collect,
    "collect-moves": _collect_moves,
    "train": _train,
    "eval": _eval,
    "baseline": _baseline,
    "merge-eval": _merge_eval,
    "publish": _publish,
    "merge": _merge,
    "push": _push,
    "info": _info,
    "repair": _repair,
    "run": _run,
    "record": _record,
    "calibrate": _calibrate,
    "goal": _goal,
    "bench": _bench,
    "score": _score,
}


def private_datasets_cache() -> Path | None:
    """Keep Hugging Face's datasets cache in a temporary folder removed at exit, unless the user chose one.

    Every ``LeRobotDataset`` opened copies the dataset's parquet files into that cache, one new
    entry per dataset state (``collect`` and ``record`` when they finish or resume, ``info``,
    ``push``): gigabytes that nothing reads again, since clipft and lerobot read the dataset's own
    files. ``HF_DATASETS_CACHE`` set in the environment is left alone. Returns the folder used.
    """
    import os

    if "HF_DATASETS_CACHE" in os.environ:
        return None
    import atexit
    import shutil
    import tempfile

    path = Path(tempfile.mkdtemp(prefix="clipft-hf-datasets-"))
    os.environ["HF_DATASETS_CACHE"] = str(path)  # read by `datasets` when it is imported (workers too)
    if "datasets.config" in sys.modules:  # already imported (clipft used as a library)
        sys.modules["datasets.config"].HF_DATASETS_CACHE = path
    atexit.register(shutil.rmtree, path, ignore_errors=True)
    return path


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(USAGE)
        return 0 if argv else 2
    if argv[0] in ("-V", "--version"):
        print(f"clipft {__version__}")
        return 0
    command, rest = argv[0], argv[1:]
    if command not in COMMANDS:
        print(f"error: unknown command {command!r}; commands: {', '.join(COMMANDS)}\n", file=sys.stderr)
        print(USAGE, file=sys.stderr)
        return 2
    from clipft.errors import TaskError

    private_datasets_cache()
    try:
        return COMMANDS[command](rest)
    except (ConfigError, TaskError, *_user_errors()) as error:
        if os.environ.get("CLIPFT_DEBUG"):
            raise  # CLIPFT_DEBUG=1: the traceback behind the one-line message
        print(f"error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        # outside a step loop (loading, setup) or a second Ctrl-C: a message, not a traceback
        print(
            f"clipft {command}: interrupted (inside a run, one Ctrl-C stops it at its next safe point)",
            file=sys.stderr,
        )
        return 130


def _user_errors() -> tuple[type[BaseException], ...]:
    errors: list[type[BaseException]] = [FileNotFoundError]
    for module, name in (
        ("clipft.collect.merge", "MergeError"),
        ("clipft.collect.integrity", "DatasetDamaged"),
        ("clipft.sim.metaworld_scene", "RenderBackendError"),
        ("clipft.models", "ModelError"),
        ("clipft.robots.fiducial", "FiducialError"),
    ):
        if module in sys.modules:
            errors.append(getattr(sys.modules[module], name))
    return tuple(errors)


if __name__ == "__main__":
    sys.exit(main())

"""``evaluate(cfg)``: the paper's Tables 4 (closed-loop success) and 5 (text accuracy), with plots.

Success follows the paper's rule (the handle within the task's tolerance of its target, along
the handle's motion). The paper does not say whether at the last step or at any step: both are
recorded; ``table.md`` leads with any-step success (the handle reached the goal during the
trial) and gives the last-step table and MetaWorld's own ``info['success']`` rule beside it.
Finished trials are appended to ``episodes.jsonl`` as they end, so an interrupted evaluation
keeps them and ``--resume`` runs only the rest.
"""

from __future__ import annotations

import dataclasses
import json
import os
import re
import shutil
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from clipft.collect.config import ConfigError
from clipft.control.closed_loop import PROBE_DISTANCE_LABELS, GoalScorer, NullScorer, run_trials
from clipft.eval.config import EvalConfig, ScorerConfig
from clipft.interrupt import StopRequest
from clipft.sim.metaworld_scene import Variation
from clipft.tasks import TaskSpec, resolve_tasks

EPISODES = "episodes.jsonl"
WORKERS = ".workers"


def protocol_set_size(task: TaskSpec | None) -> int:
    """Trials in one protocol set of ``task`` (P positions x R trials each); 0 when it has no sets."""
    if task is None or not task.eval_positions or not task.eval_trials_per_position:
        return 0
    return task.eval_positions * task.eval_trials_per_position


def protocol_trial(seed: int, trial: int, task: TaskSpec | None = None) -> tuple[int, int]:
    """(seed, trial) of the run that a trial repeats: trial k of a task with protocol sets of size S is
    trial k mod S of seed + k // S, so ``--trials=150`` at seed 0 is exactly the five 30-trial runs at
    seeds 0 .. 4, the same initial positions and random moves."""
    size = protocol_set_size(task)
    if not size:
        return seed, trial
    return seed + trial // size, trial % size


def trial_variation(seed: int, trial: int, task: TaskSpec | None = None) -> Variation:
    """The task variation of a trial; a task with ``eval_positions`` P starts trial k from position k mod P
    of its protocol set (the paper's real-robot protocol: 5 initial positions x 6 trials)."""
    seed, trial = protocol_trial(seed, trial, task)
    if task is not None and task.eval_positions:
        return Variation.for_episode(seed, trial % task.eval_positions)
    return Variation.for_episode(seed, trial)


def load_scorer_models(scorers: list[ScorerConfig], names: set[str] | None = None) -> dict[str, list]:
    """The loaded models (``load_model``) of each CLIP column (of ``names``, if given), by column name:
    a list holding the column's one model. A model that several columns use is loaded once."""
    from clipft.models import load_model

    cache: dict[str, tuple] = {}
    loaded = {}
    for scorer in scorers:
        if scorer.models() and (names is None or scorer.name in names):
            for model in scorer.models():
                if repr(model) not in cache:
                    cache[repr(model)] = load_model(model)
            loaded[scorer.name] = [cache[repr(model)] for model in scorer.models()]
    return loaded


def build_scorer(config: ScorerConfig, task: TaskSpec, loaded: dict):
    """The scorer of one column for one task; ``loaded`` is ``load_scorer_models``' answer."""
    if config.kind in ("goal", "none"):
        scorer = GoalScorer(scalar=task.goal_signal == "scalar") if config.kind == "goal" else NullScorer()
        scorer.name = config.name
        return scorer
    from clipft.control.clip_scorer import ClipScorer

    (models,) = loaded[config.name]
    return ClipScorer(config.model, task.t1, task.t2, name=config.name, loaded=models)


def _done_trials(path: Path) -> dict[tuple[str, str], set[int]]:
    done: dict[tuple[str, str], set[int]] = {}
    if path.is_file():
        for line in path.read_text().splitlines():
            if line.strip():
                record = json.loads(line)
                done.setdefault((record["task"], record["scorer"]), set()).add(record["trial"])
    return done


def check_text_accuracy_datasets(sources: list[str]) -> None:
    """Every held-out dataset must exist and carry its task's texts (checked before any trial)."""
    from clipft.collect.dataset import CLIPFT_META
    from clipft.train.data import resolve_dataset_root

    for source in sources:
        if not (resolve_dataset_root(source) / CLIPFT_META).is_file():
            raise ConfigError(
                f"held-out dataset {source}: no task texts ({CLIPFT_META} is missing); collect it with `clipft collect`"
            )


def prepare_output(cfg: EvalConfig) -> Path:
    import draccus

    output = Path(cfg.output)
    if output.exists() and any(output.iterdir()) and not cfg.resume:
        raise ConfigError(
            f"{output} already holds an evaluation; pass --resume to complete it, or choose another --output"
        )
    output.mkdir(parents=True, exist_ok=True)
    temporary = output / "config.yaml.tmp"  # replaced in one rename: a kill never leaves half a config
    with temporary.open("w") as stream:
        stream.write(f"# Repeat: clipft eval {output / 'config.yaml'}\n")
        draccus.dump(dataclasses.replace(cfg, resume=False), stream)
    os.replace(temporary, output / "config.yaml")
    return output


@dataclass(frozen=True)
class TrialBatch:
    """Trials of one task and scorer that run in lockstep (one world, one batched forward per step)."""

    task: str
    scorer: str
    trials: tuple[int, ...]


def plan_batches(cfg: EvalConfig, tasks: list[TaskSpec], done: dict) -> list[TrialBatch]:
    """This shard's unfinished trials, in lockstep batches, task by task and scorer by scorer."""
    wanted = cfg.shard_trials()
    batches = []
    for task in tasks:
        for scorer in cfg.scorers:
            finished = done.get((task.name, scorer.name), set())
            pending = [trial for trial in wanted if trial not in finished]
            for start in range(0, len(pending), cfg.lockstep):
                batches.append(TrialBatch(task.name, scorer.name, tuple(pending[start : start + cfg.lockstep])))
    return batches


def trial_rngs(seed: int, task: str | TaskSpec, scorer: str, trials) -> list[np.random.Generator]:
    """One generator per trial: a trial's random moves do not depend on its batch, shard or worker
    (nor on its protocol set's place in a longer run: ``protocol_trial``)."""
    spec = task if isinstance(task, TaskSpec) else None
    key = zlib.crc32(f"{spec.name if spec else task}/{scorer}".encode())
    generators = []
    for trial in trials:
        run_seed, run_trial = protocol_trial(seed, trial, spec)
        generators.append(np.random.default_rng([run_seed, key, run_trial]))
    return generators


def gif_path(output: Path, task: str, scorer: str) -> Path:
    return output / f"gif_{task}_{re.sub(r'[^A-Za-z0-9._-]+', '_', scorer)}.gif"


def save_gif(path: Path, frames: list[np.ndarray], frame_ms: int = 100) -> None:
    from PIL import Image

    images = [Image.fromarray(frame) for frame in frames]
    partial = path.with_name(path.name + ".partial")
    images[0].save(partial, format="GIF", save_all=True, append_images=images[1:], duration=frame_ms, loop=0)
    partial.replace(path)


def column_controller(cfg: EvalConfig, scorer: ScorerConfig, task: TaskSpec | None = None):
    """The suite's controller with the column's ``follow``, then the task's own gains where the suite left
    a field at its default (e.g. c = 0.02 for box-rearrangement; with follow, the task's follow gains),
    then the column's ``signal_radius``."""
    from clipft.control.controller import ControllerConfig

    controller = cfg.controller
    if scorer.follow is not None:
        controller = dataclasses.replace(controller, follow=scorer.follow)
    if task is not None and task.controller_defaults:
        defaults = ControllerConfig()
        kept = {
            name: value
            for name, value in task.controller_overrides(follow=controller.follow).items()
            if getattr(controller, name) == getattr(defaults, name)
        }
        controller = dataclasses.replace(controller, **kept)
    if scorer.signal_radius is None:
        return controller
    return dataclasses.replace(controller, signal_radius=scorer.signal_radius)


def record_in_model_cards(cfg: EvalConfig, output: Path) -> list[Path]:
    """Add this evaluation's tables to the model card of every clipft export it scored."""
    from clipft.train.export import attach_evaluation

    recorded = []
    sources = [model.pretrained for scorer in cfg.scorers for model in scorer.models()]
    for source in sources:
        if not source.startswith("local-dir:"):
            continue
        export = Path(source.removeprefix("local-dir:"))
        if any(path.parent.parent == export for path in recorded):
            continue  # several columns of one model: one record
        if (export / "clipft.json").is_file() and (export / "README.md").is_file():
            table = (output / "table.md").read_text()
            recorded.append(attach_evaluation(export, output.name, table, f"clipft eval {output / 'config.yaml'}"))
    return recorded


def run_batches(cfg: EvalConfig, batches: list[TrialBatch], loaded: dict, episodes_path: Path, stop, on_done) -> None:
    """Run the batches, appending one record per finished trial to ``episodes_path``."""
    from clipft.control.sim_world import SimWorld, fast_render_options

    tasks = {task.name: task for task in resolve_tasks(cfg.tasks)}
    scorer_configs = {scorer.name: scorer for scorer in cfg.scorers}
    scorers: dict = {}
    for batch in batches:
        if stop:
            return
        task = tasks[batch.task]
        key = (batch.task, batch.scorer)
        steps = cfg.steps or task.episode_steps
        if scorer_configs[batch.scorer].kind == "ppo":  # a learned policy acts instead of the controller
            from clipft.baseline.ppo import load_policy, run_policy_trials

            if batch.scorer not in scorers:
                scorers[batch.scorer] = load_policy(scorer_configs[batch.scorer].policy)
            variations = [trial_variation(cfg.seed, trial, task) for trial in batch.trials]
            rngs = None
            if not scorer_configs[batch.scorer].deterministic:
                rngs = trial_rngs(cfg.seed, task, batch.scorer, batch.trials)
            records = run_policy_trials(scorers[batch.scorer], task, variations, steps, stop, cfg.substeps, rngs)
        else:
            if key not in scorers:
                scorers[key] = build_scorer(scorer_configs[batch.scorer], task, loaded)
            scorer = scorers[key]
            gif_row = batch.trials.index(0) if cfg.gif and 0 in batch.trials else None
            world = SimWorld(
                task,
                len(batch.trials),
                camera=cfg.camera,
                image_size=cfg.image_size,
                render=scorer.needs_images,
                steps=steps,
                substeps=cfg.substeps,
                **fast_render_options(cfg.fast_render, scorer, cfg.image_size),  # clipft.control.sim_world
            )
            try:
                records = run_trials(
                    world,
                    scorer,
                    [trial_variation(cfg.seed, trial, task) for trial in batch.trials],
                    steps,
                    task.success_distance,
                    column_controller(cfg, scorer_configs[batch.scorer], task),
                    trial_rngs(cfg.seed, task, batch.scorer, batch.trials),
                    stop,
                    frames_of=gif_row,
                    frame_every=cfg.gif_every,
                    stop_at_success=cfg.stop_at_success,
                )
            finally:
                world.close()
        if records is None:  # stopped mid-batch: its trials are not kept
            return
        if records.frames:
            save_gif(gif_path(Path(cfg.output), batch.task, batch.scorer), records.frames)
        lines = "".join(
            json.dumps(_episode_record(task, batch.scorer, trial, cfg.seed, steps, records, row)) + "\n"
            for row, trial in enumerate(batch.trials)
        )
        append_records(episodes_path, lines)
        on_done(len(batch.trials))


def _worker_main(cfg: EvalConfig, batches: list[TrialBatch], worker: int, event, queue) -> None:
    """Entry point of one evaluation process: runs its batches into OUTPUT/.workers/worker-<w>.jsonl."""
    import logging
    import signal

    logging.basicConfig(level=logging.WARNING)
    signal.signal(signal.SIGINT, lambda *_: event.set())  # the parent decides when to stop
    signal.signal(signal.SIGTERM, lambda *_: event.set())
    import torch

    torch.set_num_threads(1)  # the processes share the cores
    loaded = load_scorer_models(cfg.scorers, {batch.scorer for batch in batches})
    folder = Path(cfg.output) / WORKERS
    run_batches(
        cfg, batches, loaded, folder / f"worker-{worker}.jsonl", StopRequest(event, watch_parent=True), queue.put
    )


def _run_parallel(cfg: EvalConfig, batches: list[TrialBatch], episodes_path: Path, stop: StopRequest, progress) -> None:
    """Deal the batches out to ``cfg.workers`` processes; fold their records into ``episodes_path``."""
    import multiprocessing

    from clipft.interrupt import supervise

    folder = Path(cfg.output) / WORKERS
    folder.mkdir(exist_ok=True)
    context = multiprocessing.get_context("spawn")  # EGL contexts and MuJoCo do not survive fork
    queue = context.Queue()
    processes = []
    for worker in range(cfg.workers):
        share = batches[worker :: cfg.workers]
        if share:
            process = context.Process(target=_worker_main, args=(cfg, share, worker, stop.event, queue))
            process.start()
            processes.append(process)
    try:
        supervise(processes, queue, progress)
    finally:
        absorb_worker_records(Path(cfg.output), episodes_path)
    failed = [process.exitcode for process in processes if process.exitcode != 0]
    if failed:
        raise RuntimeError(
            f"{len(failed)} evaluation worker(s) failed (exit codes {failed}); their finished trials were kept in {cfg.output}"
        )


def append_records(path: Path, lines: str) -> None:
    """Append a batch's records in one write (a kill keeps all of them or cuts the last line, which
    :func:`repair_records` drops), flushed to disk before the batch counts as done."""
    descriptor = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        os.write(descriptor, lines.encode())
        os.fsync(descriptor)
    finally:
        os.close(descriptor)


def repair_records(path: Path) -> None:
    """Drop a last line cut short by a killed process, so new records start on a fresh line."""
    if not path.is_file():
        return
    data = path.read_bytes()
    if data and not data.endswith(b"\n"):
        path.write_bytes(data[: data.rfind(b"\n") + 1])


def absorb_worker_records(output: Path, episodes_path: Path) -> None:
    """Append the workers' finished trials (of this or an interrupted run) to ``episodes_path``."""
    folder = output / WORKERS
    if not folder.exists():
        return
    repair_records(episodes_path)
    done = _done_trials(episodes_path)
    lines = []
    for path in sorted(folder.glob("worker-*.jsonl")):
        repair_records(path)
        for line in path.read_text().splitlines():
            if not line.strip():
                continue
            record = json.loads(line)
            finished = done.setdefault((record["task"], record["scorer"]), set())
            if record["trial"] not in finished:
                finished.add(record["trial"])
                lines.append(line)
    if lines:
        append_records(episodes_path, "\n".join(lines) + "\n")
    shutil.rmtree(folder)


def evaluate(cfg: EvalConfig, progress_factory=None) -> dict:
    """Run every (task, scorer) trial of the suite (this shard's), then write the tables and plots."""
    cfg.validate()
    tasks = resolve_tasks(cfg.tasks)
    if cfg.threads:
        import torch

        torch.set_num_threads(cfg.threads)
    # load every model once, up front: a bad checkpoint fails before any trial
    loaded = load_scorer_models(cfg.scorers)
    if any(scorer.kind == "ppo" for scorer in cfg.scorers):
        from clipft.baseline.ppo import check_policy

        for scorer in cfg.scorers:
            if scorer.kind == "ppo":
                check_policy(scorer.policy, [task.name for task in tasks], cfg.substeps)
    check_text_accuracy_datasets(cfg.text_accuracy_datasets)
    if cfg.move_datasets:
        from clipft.eval.move_signal import move_dataset_tasks

        move_dataset_tasks(cfg.move_datasets)
    output = prepare_output(cfg)
    episodes_path = output / EPISODES
    absorb_worker_records(output, episodes_path)  # left by a killed parallel run
    repair_records(episodes_path)
    done = _done_trials(episodes_path)
    batches = plan_batches(cfg, tasks, done)

    from tqdm import tqdm

    total = len(tasks) * len(cfg.scorers) * len(cfg.shard_trials())
    progress = (progress_factory or tqdm)(
        total=total, initial=total - sum(len(b.trials) for b in batches), unit="trial", desc="eval"
    )
    parallel = cfg.workers > 1 and len(batches) > 1
    event = None
    if parallel:
        import multiprocessing

        event = multiprocessing.get_context("spawn").Event()
    with StopRequest(event) as stop:
        if parallel:
            _run_parallel(cfg, batches, episodes_path, stop, progress)
        else:
            run_batches(cfg, batches, loaded, episodes_path, stop, progress.update)
    progress.close()
    results = summarise(cfg, tasks, episodes_path)
    if cfg.text_accuracy_datasets and not stop and cfg.shard_index_and_count()[0] == 0:
        results["text_accuracy"], results["text_accuracy_by_gap"] = text_accuracy_table(cfg, tasks, loaded)
    if cfg.move_datasets and not stop and cfg.shard_index_and_count()[0] == 0:
        from clipft.eval.move_signal import move_signal_table

        results["move_signal"] = move_signal_table(cfg, tasks, loaded)
    write_outputs(output, cfg, tasks, results, episodes_path)
    results["complete"] = not stop
    if results["complete"] and cfg.record_in_model_card and cfg.shard_index_and_count()[1] == 1:
        results["model_cards"] = [str(path) for path in record_in_model_cards(cfg, output)]
    return results


def merge_evaluations(shards: list[Path], output: Path) -> dict:
    """Join the output folders of ``--shard i/N`` runs of one suite into one evaluation at ``output``."""
    import draccus

    if not shards:
        raise ConfigError("merge-eval: give the shards' output folders")
    if output.exists() and any(output.iterdir()):
        raise ConfigError(f"{output} already exists and is not empty; merge into a new folder")
    configs = []
    for shard in shards:
        path = shard / "config.yaml"
        if not path.is_file():
            raise ConfigError(f"{shard}: no config.yaml, so not a clipft eval output folder")
        configs.append(draccus.parse(EvalConfig, config_path=str(path), args=[]))

    def suite(cfg: EvalConfig) -> dict:
        return dataclasses.asdict(dataclasses.replace(cfg, output="", shard="0/1", workers=1, resume=False, gif=False))

    for shard, cfg in zip(shards[1:], configs[1:], strict=True):
        if suite(cfg) != suite(configs[0]):
            raise ConfigError(f"{shard} was run with another suite than {shards[0]}; only shards of one suite merge")
    cfg = dataclasses.replace(configs[0], output=str(output), shard="0/1", workers=1, resume=False)
    tasks = resolve_tasks(cfg.tasks)
    output.mkdir(parents=True, exist_ok=True)
    prepare_output(dataclasses.replace(cfg, resume=True))
    episodes_path = output / EPISODES
    seen: set = set()
    lines = []
    text_accuracy: dict = {}
    by_gap: dict = {}
    move_signal: dict = {}
    for shard in shards:
        absorb_worker_records(shard, shard / EPISODES)
        repair_records(shard / EPISODES)
        if (shard / EPISODES).is_file():
            for line in (shard / EPISODES).read_text().splitlines():
                if line.strip():
                    record = json.loads(line)
                    key = (record["task"], record["scorer"], record["trial"])
                    if key not in seen:
                        seen.add(key)
                        lines.append(line)
        results_path = shard / "results.json"
        if results_path.is_file():
            shard_results = json.loads(results_path.read_text())
            text_accuracy = shard_results.get("text_accuracy") or text_accuracy
            by_gap = shard_results.get("text_accuracy_by_gap") or by_gap
            move_signal = shard_results.get("move_signal") or move_signal
        for gif in shard.glob("gif_*.gif"):
            shutil.copy2(gif, output / gif.name)
    episodes_path.write_text("".join(line + "\n" for line in lines))
    results = summarise(cfg, tasks, episodes_path)
    if text_accuracy:
        results["text_accuracy"] = text_accuracy
    if by_gap:
        results["text_accuracy_by_gap"] = by_gap
    if move_signal:
        results["move_signal"] = move_signal
    write_outputs(output, cfg, tasks, results, episodes_path)
    expected = len(tasks) * len(cfg.scorers) * cfg.trials
    results["complete"] = len(seen) == expected
    if results["complete"] and cfg.record_in_model_card:
        results["model_cards"] = [str(path) for path in record_in_model_cards(cfg, output)]
    results["missing_trials"] = expected - len(seen)
    return results


def _episode_record(task: TaskSpec, scorer: str, trial: int, seed: int, steps: int, records, row: int) -> dict:
    variation = trial_variation(seed, trial, task)
    distance = records.distance[row]
    reached = np.nonzero(distance <= task.success_distance)[0]
    record = {
        "task": task.name,
        "scorer": scorer,
        "trial": trial,
        "variation_seed": variation.seed,
        "variation_index": variation.index,
        "steps": steps,
        "success_any": bool(records.success_any[row]),
        "success_final": None if records.stopped_at_success else bool(records.success_final[row]),
        "metaworld_success_any": bool(records.metaworld_success_any[row]),
        "metaworld_success_final": None if records.stopped_at_success else bool(records.metaworld_success_final[row]),
        "initial_distance": float(distance[0]),
        "final_distance": float(distance[-1]),
        "first_success_step": int(reached[0]) if len(reached) else None,
    }
    # [agreeing, counted] random (probe) and gradient moves per bin of the distance before the move
    for key, agree, count in (
        ("probe_signal", records.probe_agree, records.probe_count),
        ("gradient_signal", records.gradient_agree, records.gradient_count),
    ):
        if count is not None:
            record[key] = [[int(a), int(n)] for a, n in zip(agree[row], count[row], strict=True)]
    if trial == 0:
        record["distance"] = [round(float(value), 5) for value in distance]  # the example trial of the plots
    return record


def summarise(cfg: EvalConfig, tasks: list[TaskSpec], episodes_path: Path) -> dict:
    records = (
        [json.loads(line) for line in episodes_path.read_text().splitlines() if line.strip()]
        if episodes_path.is_file()
        else []
    )
    success: dict = {}
    for task in tasks:
        for scorer in cfg.scorers:
            rows = [row for row in records if row["task"] == task.name and row["scorer"] == scorer.name]
            if not rows:
                continue
            entry = {
                key: _mean_measured([row[key] for row in rows])
                for key in ("success_any", "success_final", "metaworld_success_any", "metaworld_success_final")
            } | {"trials": len(rows)}
            entry["success_any_ci95"] = list(wilson_interval(sum(row["success_any"] for row in rows), len(rows)))
            first = [row["first_success_step"] for row in rows if row["first_success_step"] is not None]
            entry["first_success_median"] = float(np.median(first)) if first else None
            early = sum(
                row["first_success_step"] is not None and row["first_success_step"] <= row["steps"] / 4 for row in rows
            )
            entry["success_first_quarter"] = early / len(rows)
            entry["success_first_quarter_ci95"] = list(wilson_interval(early, len(rows)))
            size = protocol_set_size(task)
            if size and max(row["trial"] for row in rows) >= size:  # more than one protocol set
                sets: dict[int, list[bool]] = {}  # by the seed whose protocol the set repeats
                for row in rows:
                    sets.setdefault(protocol_trial(cfg.seed, row["trial"], task)[0], []).append(row["success_any"])
                entry["success_any_by_set"] = {
                    str(seed): float(np.mean(values)) for seed, values in sorted(sets.items())
                }
            for kind in ("probe", "gradient"):
                moves = [row[f"{kind}_signal"] for row in rows if f"{kind}_signal" in row]
                by_bin = np.sum(moves, axis=0) if moves else np.zeros((len(PROBE_DISTANCE_LABELS), 2), dtype=int)
                agree, counted = by_bin.sum(axis=0)
                if counted:  # a scorer with a signal, on moves that changed the distance
                    entry[f"{kind}_signal_agreement"] = float(agree / counted)
                    entry[f"{kind}_moves"] = int(counted)
                    entry[f"{kind}_signal_by_distance"] = {
                        label: [float(a / n) if n else None, int(n)]
                        for label, (a, n) in zip(PROBE_DISTANCE_LABELS, by_bin, strict=True)
                    }
            success.setdefault(task.name, {})[scorer.name] = entry
    return {
        "success": success,
        "scorers": [scorer.name for scorer in cfg.scorers],
        "tasks": [task.name for task in tasks],
    }


def _mean_measured(values: list) -> float | None:
    """The mean of the measured values (None: not measured, e.g. the last step of a trial stopped at success)."""
    measured = [value for value in values if value is not None]
    return float(np.mean(measured)) if measured else None


def wilson_interval(successes: int, trials: int, z: float = 1.959964) -> tuple[float, float]:
    """The 95% Wilson score interval of a success rate (sound at 0/n and n/n, unlike the normal one)."""
    if trials <= 0:
        raise ValueError("wilson_interval: trials must be >= 1")
    rate = successes / trials
    centre = (rate + z * z / (2 * trials)) / (1 + z * z / trials)
    half = z * np.sqrt(rate * (1 - rate) / trials + z * z / (4 * trials * trials)) / (1 + z * z / trials)
    return float(max(0.0, centre - half)), float(min(1.0, centre + half))


GAP_EDGES = (0.0, 0.005, 0.01, 0.02, 0.05, float("inf"))
"""Bins of |y2 - y1| (m) for text accuracy by gap: near-ties are where a model errs."""
GAP_LABELS = ("< 0.5 cm", "0.5-1 cm", "1-2 cm", "2-5 cm", ">= 5 cm")


def accuracy_by_gap(correct, gap) -> dict[str, list]:
    """{bin label: [accuracy or None, pairs]} of per-pair correctness (bool) binned by |y2 - y1| (m)."""
    from clipft.train.loss import binned_share

    return binned_share(correct, np.ones(len(correct), dtype=bool), gap, GAP_EDGES, GAP_LABELS)


def text_accuracy_table(cfg: EvalConfig, tasks: list[TaskSpec], loaded: dict) -> tuple[dict, dict]:
    """Paper Table 5: A over random pairs of held-out frames, per task and CLIP scorer; and, beside
    it, A by |y2 - y1| (``accuracy_by_gap``)."""
    import torch

    from clipft.train.data import load_task_frames, sample_pairs
    from clipft.train.loss import margin_correct, similarity_difference

    table: dict = {}
    by_gap: dict = {}
    held_out: dict = {}  # (task, input size, crop) -> its frames, loaded once for every column and member
    scored: dict = {}  # (task, model) -> R1 - R2 of the pairs: a model in several columns is encoded once
    for scorer_config in cfg.scorers:
        if scorer_config.kind != "clip":
            continue
        for task in tasks:
            margins = []  # R1 - R2 of each pair of the column's model
            members = [build_scorer(scorer_config, task, loaded)]
            for model, member in zip(scorer_config.models(), members, strict=True):
                key = (task.name, member.image_size, tuple(member.crop or ()))
                try:
                    if key not in held_out:
                        (held_out[key],) = load_task_frames(
                            cfg.text_accuracy_datasets, member.image_size, [task.name], crop=member.crop
                        )
                except ConfigError:
                    break  # no held-out data for this task
                frames = held_out[key]
                if not margins:  # the same pairs for every column and member: the frames come in the datasets' order
                    generator = torch.Generator().manual_seed(cfg.seed)
                    _, first, second = sample_pairs([frames], cfg.text_accuracy_pairs, generator)
                    used = torch.unique(torch.cat([first, second]))
                    y1, y2 = frames.y[first], frames.y[second]
                if (task.name, repr(model)) not in scored:
                    features = torch.zeros(len(frames), member.text_features.shape[1])
                    pixels = frames.images[used]
                    features[used] = torch.cat(
                        [member.encode_pixels(pixels[start : start + 256]) for start in range(0, len(pixels), 256)]
                    )
                    margin = similarity_difference(features[first], features[second], member.text_features)
                    scored[(task.name, repr(model))] = margin
                margins.append(scored[(task.name, repr(model))])
            if not margins:
                continue
            correct = margin_correct(torch.stack(margins).mean(0), y1, y2)
            table.setdefault(task.name, {})[scorer_config.name] = float(correct.double().mean())
            by_gap.setdefault(task.name, {})[scorer_config.name] = accuracy_by_gap(correct, (y1 - y2).abs())
    return table, by_gap


def _gap_rows(by_gap: dict) -> dict:
    """{scorer: {task: bins}} from results' {task: {scorer: bins}}."""
    rows: dict = {}
    for task, scorers in by_gap.items():
        for scorer, bins in scorers.items():
            rows.setdefault(scorer, {})[task] = bins
    return rows


def _bin_cells(bins: dict) -> list[str]:
    """Table cells "value (count)" of {label: [value or None, count]} bins."""
    return [f"{value:.2f} ({count})" if value is not None else f"- ({count})" for value, count in bins.values()]


def _rate_with_interval(entry: dict | None, key: str) -> str:
    """ "rate (low-high)" of a success rate and its ``<key>_ci95``, "-" when not measured."""
    if not entry or key not in entry:
        return "-"
    low, high = entry[f"{key}_ci95"]
    return f"{entry[key]:.2f} ({low:.2f}-{high:.2f})"


def _median_step(entry: dict | None) -> str:
    if not entry or entry.get("first_success_median") is None:
        return "-"
    return f"{entry['first_success_median']:.0f}"


def _table(title: str, header: list[str], rows: list[list[str]]) -> str:
    """A markdown section: ``### title``, then a table of the header's columns and the rows' cells."""
    lines = [f"### {title}", "", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def _markdown_table(title: str, tasks: list[str], scorers: list[str], value) -> str:
    """A table of tasks (rows) by scorers (columns), each cell ``value(task, scorer)``."""
    return _table(title, ["Task", *scorers], [[task, *(value(task, scorer) for scorer in scorers)] for task in tasks])


def write_outputs(output: Path, cfg: EvalConfig, tasks: list[TaskSpec], results: dict, episodes_path: Path) -> None:
    import csv

    success, scorers, names = results["success"], results["scorers"], results["tasks"]

    def cell(key):
        def value(task, scorer):
            entry = success.get(task, {}).get(scorer)
            return f"{entry[key]:.2f}" if entry and entry[key] is not None else "-"

        return value

    def with_interval(task, scorer):
        entry = success.get(task, {}).get(scorer)
        if not entry:
            return "-"
        low, high = entry["success_any_ci95"]
        return f"{entry['success_any']:.2f} ({low:.2f}-{high:.2f})"

    parts = [
        "Success rate over the trials (paper rule: handle within the task's tolerance of its target, "
        "measured along the handle's motion). Trials per cell: "
        + ", ".join(sorted({str(entry["trials"]) for row in success.values() for entry in row.values()}))
        + "; in brackets the 95% Wilson interval.\n",
        _markdown_table("Success at any step (as in Table 4)", names, scorers, with_interval),
        _markdown_table(
            "Success within the first quarter of the episode (first success at step <= steps / 4)",
            names,
            scorers,
            lambda task, scorer: _rate_with_interval(success.get(task, {}).get(scorer), "success_first_quarter"),
        ),
        _markdown_table(
            "Median control step of the first success (trials that succeeded)",
            names,
            scorers,
            lambda task, scorer: _median_step(success.get(task, {}).get(scorer)),
        ),
        _markdown_table("Success at the last step", names, scorers, cell("success_final")),
    ]
    if any(task.simulator == "metaworld" for task in tasks):
        parts.append(
            _markdown_table("MetaWorld's info['success'], any step", names, scorers, cell("metaworld_success_any"))
        )
    by_set = {
        (task, scorer): entry["success_any_by_set"]
        for task, row in success.items()
        for scorer, entry in row.items()
        if "success_any_by_set" in entry
    }
    if by_set:
        seeds = sorted({seed for values in by_set.values() for seed in values}, key=int)
        parts.append(
            _table(
                "Success at any step per protocol set (the initial positions of one seed)",
                ["Task", "Scorer", *(f"seed {seed}" for seed in seeds)],
                [
                    [task, scorer, *(f"{values[seed]:.2f}" if seed in values else "-" for seed in seeds)]
                    for (task, scorer), values in by_set.items()
                ],
            )
        )
    if any("probe_signal_agreement" in entry for row in success.values() for entry in row.values()):

        def agreement(task, scorer):
            entry = success.get(task, {}).get(scorer) or {}
            if "probe_signal_agreement" not in entry:
                return "-"
            return f"{entry['probe_signal_agreement']:.2f} ({entry['probe_moves']})"

        parts.append(
            _markdown_table(
                "Closed-loop signal: share of the random moves whose signal had the sign of the true change of "
                "distance (moves in brackets; 0.5 is a coin)",
                names,
                scorers,
                agreement,
            )
        )
        for kind, title, overall in (
            (
                "probe",
                "Closed-loop signal agreement by the distance to the goal before the move (agreement, moves)",
                False,
            ),
            (
                "gradient",
                "The same for the gradient moves (and their repeats, controller.follow): all distances, then by"
                " distance (agreement, moves; the paper's controller does not read these signals)",
                True,
            ),
        ):
            rows = []
            for task, row in success.items():
                for scorer, entry in row.items():
                    if f"{kind}_signal_by_distance" in entry:
                        cells = _bin_cells(entry[f"{kind}_signal_by_distance"])
                        if overall:
                            cells = [f"{entry[f'{kind}_signal_agreement']:.2f} ({entry[f'{kind}_moves']})", *cells]
                        rows.append([task, scorer, *cells])
            labels = ["all", *PROBE_DISTANCE_LABELS] if overall else list(PROBE_DISTANCE_LABELS)
            parts.append(_table(title, ["Task", "Scorer", *labels], rows))
    if results.get("text_accuracy"):
        accuracy = results["text_accuracy"]
        clip_scorers = [scorer.name for scorer in cfg.scorers if scorer.kind == "clip"]
        parts.append(
            _markdown_table(
                f"Text accuracy A on {cfg.text_accuracy_pairs} held-out pairs per task (as in Table 5)",
                names,
                clip_scorers,
                lambda task, scorer: f"{accuracy[task][scorer]:.3f}" if scorer in accuracy.get(task, {}) else "-",
            )
        )
    for scorer, rows in _gap_rows(results.get("text_accuracy_by_gap") or {}).items():
        parts.append(
            _table(
                f"Text accuracy A of {scorer} by |y2 - y1| (accuracy, pairs)",
                ["Task", *GAP_LABELS],
                [[task, *_bin_cells(bins)] for task, bins in rows.items()],
            )
        )
    if results.get("move_signal"):
        from clipft.eval.move_signal import move_signal_markdown

        parts += move_signal_markdown(results["move_signal"], _table)
    (output / "table.md").write_text("\n".join(parts))
    (output / "results.json").write_text(json.dumps(results, indent=2) + "\n")
    with (output / "results.csv").open("w", newline="") as stream:
        writer = csv.writer(stream)
        writer.writerow(
            [
                "task",
                "scorer",
                "trials",
                "success_any",
                "success_any_ci95_low",
                "success_any_ci95_high",
                "success_final",
                "metaworld_success_any",
                "metaworld_success_final",
                "probe_signal_agreement",
                "gradient_signal_agreement",
                "success_first_quarter",
                "first_success_median",
            ]
        )
        for task, row in success.items():
            for scorer, entry in row.items():
                writer.writerow(
                    [
                        task,
                        scorer,
                        entry["trials"],
                        entry["success_any"],
                        *entry["success_any_ci95"],
                        entry["success_final"],
                        entry["metaworld_success_any"],
                        entry["metaworld_success_final"],
                        entry.get("probe_signal_agreement", ""),
                        entry.get("gradient_signal_agreement", ""),
                        entry.get("success_first_quarter", ""),
                        "" if entry.get("first_success_median") is None else entry["first_success_median"],
                    ]
                )
    plot_results(output, tasks, results, episodes_path)


def plot_results(output: Path, tasks: list[TaskSpec], results: dict, episodes_path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    records = (
        [json.loads(line) for line in episodes_path.read_text().splitlines() if line.strip()]
        if episodes_path.is_file()
        else []
    )
    for task in tasks:
        examples = [row for row in records if row["task"] == task.name and "distance" in row]
        if not examples:
            continue
        figure, axis = plt.subplots(figsize=(6, 3.5), dpi=100)
        for row in examples:
            axis.plot(row["distance"], label=row["scorer"])
        axis.axhline(task.success_distance, color="grey", linestyle="--", label="success tolerance")
        axis.set_xlabel("control step")
        axis.set_ylabel("handle distance to goal (m)")
        axis.set_title(f"{task.name}: trial 0")
        axis.legend()
        figure.tight_layout()
        figure.savefig(output / f"distance_{task.name}.png")
        plt.close(figure)
    success, scorers = results["success"], results["scorers"]
    names = [task.name for task in tasks if task.name in success]
    if names:
        figure, axis = plt.subplots(figsize=(max(6, 1.4 * len(names)), 3.5), dpi=100)
        width = 0.8 / max(1, len(scorers))
        for number, scorer in enumerate(scorers):
            values = [success[name].get(scorer, {}).get("success_any", 0.0) for name in names]
            axis.bar(np.arange(len(names)) + number * width, values, width, label=scorer)
        axis.set_xticks(np.arange(len(names)) + width * (len(scorers) - 1) / 2, names, rotation=20)
        axis.set_ylim(0, 1.05)
        axis.set_ylabel("success rate (any step)")
        axis.legend()
        figure.tight_layout()
        figure.savefig(output / "success.png")
        plt.close(figure)

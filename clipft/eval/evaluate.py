"""``evaluate(cfg)``: the paper's Tables 4 (closed-loop success) and 5 (text accuracy), with plots.

Success follows the paper's rule (the handle within the task's tolerance of its target, along
the handle's motion). The paper does not say whether at the last step or at any step: both are
recorded; ``table.md`` leads with any-step success (the handle reached the goal during the
trial) and gives the last-step table and MetaWorld's own ``info['success']`` rule beside it.
Finished trials are appended to ``episodes.jsonl`` as they end, so an interrupted evaluation
keeps them and ``--resume`` runs only the rest.

The steps live in their own modules: ``protocol`` (which trial is which), ``runner`` (lockstep
batches, workers), ``records`` (episodes.jsonl), ``statistics``, ``text_accuracy``,
``move_signal``, ``report`` (table.md, results.json, results.csv) and ``plots``; the scorers of
the columns come from ``clipft.scorers``.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import os
import shutil
from pathlib import Path

from clipft.errors import ConfigError
from clipft.eval.config import EvalConfig
from clipft.eval.records import EPISODES, absorb_worker_records, done_trials, repair_records
from clipft.eval.report import write_outputs
from clipft.eval.runner import plan_batches, run_batches, run_parallel
from clipft.eval.statistics import summarise
from clipft.eval.text_accuracy import check_text_accuracy_datasets, text_accuracy_table
from clipft.interrupt import StopRequest
from clipft.scorers import check_column_policies, load_scorer_models
from clipft.tasks import resolve_tasks
from clipft.workers import resolve_workers, stop_event


def prepare_output(cfg: EvalConfig) -> Path:
    """The run folder, with the resolved config.yaml that repeats the run; a folder holding an
    evaluation is only reused with ``--resume``."""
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


def evaluate(cfg: EvalConfig, progress_factory=None) -> dict:
    """Run every (task, scorer) trial of the suite (this shard's), then write the tables and plots."""
    cfg.validate()
    tasks = resolve_tasks(cfg.tasks)
    if cfg.threads:
        import torch

        torch.set_num_threads(cfg.threads)
    # load every model once, up front: a bad checkpoint fails before any trial
    loaded = load_scorer_models(cfg.scorers)
    check_column_policies(cfg.scorers, [task.name for task in tasks], cfg.substeps)
    check_text_accuracy_datasets(cfg.text_accuracy_datasets)
    if cfg.move_datasets:
        from clipft.eval.move_signal import move_dataset_tasks

        move_dataset_tasks(cfg.move_datasets)
    output = prepare_output(cfg)
    if cfg.reference_path_columns():
        logging.getLogger(__name__).warning(
            "fast_render is off for %s: noise, blur and jpeg corrupt the whole camera image, as a real camera's, "
            "so these columns render it and crop and resize it (the reference path)",
            ", ".join(cfg.reference_path_columns()),
        )
    episodes_path = output / EPISODES
    absorb_worker_records(output, episodes_path)  # left by a killed parallel run
    repair_records(episodes_path)
    batches = plan_batches(cfg, tasks, done_trials(episodes_path))
    # config.yaml keeps the requested count (0: auto) so that a repeat fits its own machine
    cfg = dataclasses.replace(cfg, workers=resolve_workers(cfg.workers, len(batches)))

    from tqdm import tqdm

    total = cfg.cells(tasks) * len(cfg.shard_trials())
    progress = (progress_factory or tqdm)(
        total=total, initial=total - sum(len(b.trials) for b in batches), unit="trial", desc="eval"
    )
    parallel = cfg.workers > 1 and len(batches) > 1
    progress.set_postfix_str(f"{cfg.workers if parallel else 1} worker(s)")
    with StopRequest(stop_event() if parallel else None) as stop:
        if parallel:
            run_parallel(cfg, batches, episodes_path, stop, progress)
        else:
            run_batches(cfg, batches, loaded, episodes_path, stop, progress.update)
    progress.close()
    results = summarise(cfg, tasks, episodes_path)
    first_shard = cfg.shard_index_and_count()[0] == 0
    if cfg.text_accuracy_datasets and not stop and first_shard:
        results["text_accuracy"], results["text_accuracy_by_gap"] = text_accuracy_table(cfg, tasks, loaded)
    if cfg.move_datasets and not stop and first_shard:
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
    expected = cfg.cells(tasks) * cfg.trials
    results["complete"] = len(seen) == expected
    if results["complete"] and cfg.record_in_model_card:
        results["model_cards"] = [str(path) for path in record_in_model_cards(cfg, output)]
    results["missing_trials"] = expected - len(seen)
    return results

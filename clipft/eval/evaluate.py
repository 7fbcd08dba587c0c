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
import zlib
from pathlib import Path

import numpy as np

from clipft.collect.config import ConfigError
from clipft.control.closed_loop import GoalScorer, run_trials
from clipft.eval.config import EvalConfig, ScorerConfig
from clipft.interrupt import StopRequest
from clipft.sim.metaworld_scene import Variation
from clipft.tasks import TaskSpec, resolve_tasks

EPISODES = "episodes.jsonl"


def trial_variation(seed: int, trial: int) -> Variation:
    return Variation.for_episode(seed, trial)


def build_scorer(config: ScorerConfig, task: TaskSpec, loaded: dict):
    """The scorer of one column for one task; ``loaded`` maps CLIP scorer names to their loaded models."""
    if config.kind == "goal":
        scorer = GoalScorer()
        scorer.name = config.name
        return scorer
    from clipft.control.clip_scorer import ClipScorer

    return ClipScorer(config.model, task.t1, task.t2, name=config.name, loaded=loaded[config.name])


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
    with (output / "config.yaml").open("w") as stream:
        stream.write(f"# Repeat: clipft eval {output / 'config.yaml'}\n")
        draccus.dump(dataclasses.replace(cfg, resume=False), stream)
    return output


def evaluate(cfg: EvalConfig, progress_factory=None) -> dict:
    """Run every (task, scorer) trial of the suite, then write the tables and plots."""
    cfg.validate()
    tasks = resolve_tasks(cfg.tasks)
    from clipft.models import load_model

    # load every model once, up front: a bad checkpoint fails before any trial
    loaded = {scorer.name: load_model(scorer.model) for scorer in cfg.scorers if scorer.kind == "clip"}
    check_text_accuracy_datasets(cfg.text_accuracy_datasets)
    output = prepare_output(cfg)
    episodes_path = output / EPISODES
    done = _done_trials(episodes_path)

    from tqdm import tqdm

    from clipft.control.metaworld_world import MetaWorldWorld

    total = len(tasks) * len(cfg.scorers) * cfg.trials
    already = sum(len(trials) for trials in done.values())
    progress = (progress_factory or tqdm)(total=total, initial=already, unit="trial", desc="eval")
    with StopRequest() as stop:
        for task in tasks:
            steps = cfg.steps or task.episode_steps
            for scorer_config in cfg.scorers:
                finished = done.get((task.name, scorer_config.name), set())
                pending = [trial for trial in range(cfg.trials) if trial not in finished]
                if not pending or stop:
                    continue
                scorer = build_scorer(scorer_config, task, loaded)
                progress.set_postfix_str(f"{task.name} / {scorer_config.name}")
                for start in range(0, len(pending), cfg.lockstep):
                    if stop:
                        break
                    chunk = pending[start : start + cfg.lockstep]
                    world = MetaWorldWorld(
                        task,
                        len(chunk),
                        camera=cfg.camera,
                        image_size=cfg.image_size,
                        render=scorer.needs_images,
                        steps=steps,
                    )
                    rng = np.random.default_rng(
                        [cfg.seed, zlib.crc32(f"{task.name}/{scorer_config.name}".encode()), chunk[0]]
                    )
                    try:
                        records = run_trials(
                            world,
                            scorer,
                            [trial_variation(cfg.seed, trial) for trial in chunk],
                            steps,
                            task.success_distance,
                            cfg.controller,
                            rng,
                            stop,
                        )
                    finally:
                        world.close()
                    if records is None:  # stopped mid-chunk: its trials are not kept
                        break
                    with episodes_path.open("a") as stream:
                        for row, trial in enumerate(chunk):
                            stream.write(
                                json.dumps(
                                    _episode_record(task, scorer_config.name, trial, cfg.seed, steps, records, row)
                                )
                                + "\n"
                            )
                    progress.update(len(chunk))
    progress.close()
    results = summarise(cfg, tasks, episodes_path)
    if cfg.text_accuracy_datasets and not stop:
        results["text_accuracy"] = text_accuracy_table(cfg, tasks, loaded)
    write_outputs(output, cfg, tasks, results, episodes_path)
    results["complete"] = not stop
    return results


def _episode_record(task: TaskSpec, scorer: str, trial: int, seed: int, steps: int, records, row: int) -> dict:
    variation = trial_variation(seed, trial)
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
        "success_final": bool(records.success_final[row]),
        "metaworld_success_any": bool(records.metaworld_success_any[row]),
        "metaworld_success_final": bool(records.metaworld_success_final[row]),
        "initial_distance": float(distance[0]),
        "final_distance": float(distance[-1]),
        "first_success_step": int(reached[0]) if len(reached) else None,
    }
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
            success.setdefault(task.name, {})[scorer.name] = {
                key: float(np.mean([row[key] for row in rows]))
                for key in ("success_any", "success_final", "metaworld_success_any", "metaworld_success_final")
            } | {"trials": len(rows)}
    return {
        "success": success,
        "scorers": [scorer.name for scorer in cfg.scorers],
        "tasks": [task.name for task in tasks],
    }


def text_accuracy_table(cfg: EvalConfig, tasks: list[TaskSpec], loaded: dict) -> dict:
    """Paper Table 5: A over random pairs of held-out frames, per task and CLIP scorer."""
    import torch

    from clipft.train.data import load_task_frames, sample_pairs
    from clipft.train.loss import text_accuracy

    table: dict = {}
    for scorer_config in cfg.scorers:
        if scorer_config.kind != "clip":
            continue
        for task in tasks:
            scorer = build_scorer(scorer_config, task, loaded)
            try:
                frames = load_task_frames(cfg.text_accuracy_datasets, scorer.image_size, [task.name])[0]
            except ConfigError:
                continue  # no held-out data for this task
            generator = torch.Generator().manual_seed(cfg.seed)
            _, first, second = sample_pairs([frames], cfg.text_accuracy_pairs, generator)
            used = torch.unique(torch.cat([first, second]))
            features = torch.zeros(len(frames), scorer.text_features.shape[1])
            images = frames.images[used].permute(0, 2, 3, 1).numpy()
            features[used] = torch.cat(
                [scorer.encode(images[start : start + 256]) for start in range(0, len(images), 256)]
            )
            table.setdefault(task.name, {})[scorer_config.name] = text_accuracy(
                features[first], features[second], scorer.text_features, frames.y[first], frames.y[second]
            )
    return table


def _markdown_table(title: str, tasks: list[str], scorers: list[str], value) -> str:
    lines = [f"### {title}", "", "| Task | " + " | ".join(scorers) + " |", "|---|" + "---|" * len(scorers)]
    for task in tasks:
        cells = [value(task, scorer) for scorer in scorers]
        lines.append(f"| {task} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_outputs(output: Path, cfg: EvalConfig, tasks: list[TaskSpec], results: dict, episodes_path: Path) -> None:
    import csv

    success, scorers, names = results["success"], results["scorers"], results["tasks"]

    def cell(key):
        def value(task, scorer):
            entry = success.get(task, {}).get(scorer)
            return f"{entry[key]:.2f}" if entry else "-"

        return value

    parts = [
        "Success rate over the trials (paper rule: handle within the task's tolerance of its target, "
        "measured along the handle's motion). Trials per cell: "
        + ", ".join(sorted({str(entry["trials"]) for row in success.values() for entry in row.values()}))
        + ".\n",
        _markdown_table("Success at any step (as in Table 4)", names, scorers, cell("success_any")),
        _markdown_table("Success at the last step", names, scorers, cell("success_final")),
        _markdown_table("MetaWorld's info['success'], any step", names, scorers, cell("metaworld_success_any")),
    ]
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
                "success_final",
                "metaworld_success_any",
                "metaworld_success_final",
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
                        entry["success_final"],
                        entry["metaworld_success_any"],
                        entry["metaworld_success_final"],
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

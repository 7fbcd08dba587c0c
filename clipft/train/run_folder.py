"""A run's folder: its saved config, checkpoints and metrics, safe against kill -9.

One module for the folder rules the trainer (``clipft train``) and the PPO baseline
(``clipft baseline ppo``) share. A run folder is never overwritten: a folder that holds a run is
refused unless ``--resume`` is passed, and a resumed run must have the settings it was started
with. ``config.yaml`` is written atomically. A checkpoint is written into a hidden temporary
folder, its files flushed to disk, its state file written last, and renamed to
``checkpoints/<prefix>-N`` only when complete, so ``--resume`` never sees a half-written one;
old checkpoints are removed only after the new one is in place, so the last complete checkpoint
always survives. Metrics are one JSON row per line in ``metrics.jsonl`` (and ``metrics.csv``
written from it); on resume (the trainer's and PPO's) the rows logged after the checkpoint (by
a run killed later) are dropped: the resumed run logs those steps again.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import os
import shutil
from collections.abc import Callable
from pathlib import Path

from accelerate.tracking import GeneralTracker

from clipft.errors import ConfigError

CHECKPOINTS = "checkpoints"
CONFIG = "config.yaml"
METRICS = "metrics.jsonl"
STATE = "trainer_state.json"
"""Written last inside a trainer checkpoint: the step it holds."""


def _fsync_tree(folder: Path) -> None:
    """Flush every file of ``folder`` and the folder entries themselves to disk (for a power cut;
    a killed process loses nothing the kernel already has)."""
    for path in sorted(folder.rglob("*")):
        if path.is_file():
            with open(path, "rb") as stream:
                os.fsync(stream.fileno())
    for directory in [folder, *(path for path in folder.rglob("*") if path.is_dir())]:
        _fsync_directory(directory)


def _fsync_directory(directory: Path) -> None:
    descriptor = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(descriptor)
    finally:
        os.close(descriptor)


def _step_of(path: Path) -> int:
    return int(path.name.split("-")[1])


def checkpoints(run: Path, prefix: str = "step", state: str = STATE) -> list[Path]:
    """Complete checkpoints ``<prefix>-N`` of ``run`` (those holding their ``state`` file), oldest first."""
    folder = run / CHECKPOINTS
    if not folder.exists():
        return []
    found = [
        path for path in folder.glob(f"{prefix}-*") if path.name.split("-")[1].isdigit() and (path / state).is_file()
    ]
    return sorted(found, key=_step_of)


def latest_checkpoint(run: Path) -> Path | None:
    """The trainer's newest complete checkpoint (None if none)."""
    complete = checkpoints(run)
    return complete[-1] if complete else None


def checkpoint_paths(run: Path, prefix: str, number: int) -> tuple[Path, Path]:
    """(``checkpoints/<prefix>-N``, the hidden partial folder its files are written into first)."""
    folder = run / CHECKPOINTS / f"{prefix}-{number:07d}"
    return folder, folder.with_name(f".{folder.name}.partial")


def commit_checkpoint(partial: Path, folder: Path, state: str, state_text: str, keep: int) -> Path:
    """Make the written ``partial`` folder the checkpoint ``folder``: the ``state`` file last,
    everything fsynced, one rename; then keep the newest ``keep`` and drop partials of killed runs."""
    (partial / state).write_text(state_text)
    _fsync_tree(partial)
    replaced = folder.with_name(f".{folder.name}.replaced")
    if folder.exists():  # the same step saved again (a stop right after a scheduled checkpoint)
        os.replace(folder, replaced)
    os.replace(partial, folder)
    _fsync_directory(folder.parent)
    if replaced.exists():
        shutil.rmtree(replaced)
    prefix = folder.name.split("-")[0]
    for old in checkpoints(folder.parent.parent, prefix, state)[:-keep]:
        shutil.rmtree(old)
    for leftover in folder.parent.glob(f".{prefix}-*"):  # partial folders of killed runs
        if leftover.name != partial.name:
            shutil.rmtree(leftover, ignore_errors=True)
    return folder


def write_checkpoint(
    run: Path, prefix: str, number: int, write: Callable[[Path], None], state: str, state_text: str, keep: int
) -> Path:
    """A one-process checkpoint ``checkpoints/<prefix>-N``: ``write(partial)`` writes its files,
    then :func:`commit_checkpoint`."""
    folder, partial = checkpoint_paths(run, prefix, number)
    if partial.exists():
        shutil.rmtree(partial)
    partial.mkdir(parents=True)
    write(partial)
    return commit_checkpoint(partial, folder, state, state_text, keep)


def save_checkpoint(accelerator, run: Path, step: int, keep: int) -> Path:
    """The trainer's ``checkpoints/step-N``: accelerate's ``save_state`` (every process) into the
    partial folder, then :func:`commit_checkpoint` with ``trainer_state.json`` on the main process."""
    folder, partial = checkpoint_paths(run, "step", step)
    if accelerator.is_main_process and partial.exists():
        shutil.rmtree(partial)
    accelerator.wait_for_everyone()
    accelerator.save_state(str(partial))
    accelerator.wait_for_everyone()
    if accelerator.is_main_process:
        commit_checkpoint(partial, folder, STATE, json.dumps({"step": step}) + "\n", keep)
    accelerator.wait_for_everyone()
    return folder


def append_metrics(run: Path, row: dict) -> None:
    """One row appended to ``metrics.jsonl``."""
    with (run / METRICS).open("a") as stream:
        stream.write(json.dumps(row) + "\n")


class MetricsFile(GeneralTracker):
    """accelerate's tracker for ``metrics.jsonl``: ``accelerator.log(values, step)`` appends the row
    ``{"step": step, **values}`` (main process only), so the file's format and its resume rule
    (:func:`trim_metrics`) are the ones the PPO baseline's rows follow too."""

    name = "clipft_metrics"
    requires_logging_directory = False
    main_process_only = True

    def __init__(self, run: Path):
        super().__init__()
        self.run = Path(run)

    @property
    def tracker(self) -> Path:
        return self.run / METRICS

    def log(self, values: dict, step: int | None = None, **kwargs) -> None:
        append_metrics(self.run, {"step": step, **values})


def trim_metrics(run: Path, step: int, key: str = "step") -> None:
    """Drop metrics rows whose ``key`` is past ``step`` (the trainer's step, PPO's update) and a last
    line cut short: what a run killed after its last checkpoint logged, and its resume logs again."""
    path = run / METRICS
    if not path.is_file():
        return
    kept = []
    for line in path.read_text().splitlines(keepends=True):
        if not line.endswith("\n"):
            break
        try:
            row = json.loads(line)
        except ValueError:
            break
        if row.get(key, 0) <= step:
            kept.append(line)
    temporary = path.with_name(path.name + ".tmp")
    temporary.write_text("".join(kept))
    os.replace(temporary, path)


def metrics_to_csv(run: Path, leading: tuple[str, ...] = ("step",)) -> Path:
    """metrics.jsonl -> metrics.csv (one column per key seen; the ``leading`` keys first)."""
    rows = [json.loads(line) for line in (run / METRICS).read_text().splitlines() if line.strip()]
    columns = sorted({key for row in rows for key in row}, key=lambda key: (key not in leading, key))
    path = run / "metrics.csv"
    with path.open("w", newline="") as stream:
        writer = csv.DictWriter(stream, fieldnames=columns)
        writer.writeheader()
        writer.writerows(rows)
    return path


def check_run_folder(cfg, config_type, command: str, resumable: tuple[str, ...] = ("resume",)) -> None:
    """Refuse a folder that holds a run unless ``cfg.resume``; on resume, refuse settings that differ
    from the saved ``config.yaml`` (except the ``resumable`` ones), naming them and the command to use."""
    import draccus

    run = Path(cfg.output)
    saved_config = run / CONFIG
    if run.exists() and any(run.iterdir()) and not cfg.resume:
        raise ConfigError(f"{run} already holds a run; pass --resume to continue it, or choose another --output")
    if cfg.resume and saved_config.is_file():
        with saved_config.open() as stream:
            saved = dataclasses.asdict(draccus.load(config_type, stream))
        current = dataclasses.asdict(cfg)
        differing = [key for key, value in current.items() if key not in resumable and saved.get(key) != value]
        if differing:
            raise ConfigError(
                f"--resume: {run} was started with other settings ({', '.join(differing)}); "
                f"resume it with `{command} {saved_config} --resume`"
            )


EXPORT_SETTINGS = ("resume", "wise_ft", "signal_scale")
"""Settings a resumed training may change: what its export does to the trained weights, not what it learns
(``clipft train RUN/config.yaml --resume --signal_scale 0.05`` re-exports a finished run)."""


def prepare_run_folder(cfg) -> Path | None:
    """Check the trainer's run folder; return the checkpoint to resume from (or None). Never overwrites.

    On resume, metrics logged after that checkpoint are dropped (:func:`trim_metrics`).
    """
    from clipft.train.config import TrainConfig

    check_run_folder(cfg, TrainConfig, "clipft train", EXPORT_SETTINGS)
    if not cfg.resume:
        return None
    run = Path(cfg.output)
    checkpoint = latest_checkpoint(run)
    trim_metrics(run, _step_of(checkpoint) if checkpoint is not None else 0)
    return checkpoint


def save_config(cfg, path: Path, command: str = "clipft train") -> None:
    """Write the resolved config (atomically: a killed run never leaves half a config.yaml)."""
    import draccus

    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_name(path.name + ".tmp")
    with temporary.open("w") as stream:
        stream.write(f"# Repeat: {command} {path}   (continue it: add --resume)\n")
        draccus.dump(dataclasses.replace(cfg, resume=False), stream)
    os.replace(temporary, path)

"""A training run's folder: its saved config, checkpoints and metrics, safe against kill -9.

A checkpoint is written into a hidden temporary folder, its files flushed to disk, and renamed
to ``checkpoints/step-N`` only when complete, so ``--resume`` never sees a half-written one; old
checkpoints are removed only after the new one is in place, so the last complete checkpoint
always survives. On resume, metrics logged after that checkpoint (by a run killed later) are
dropped: the resumed run logs those steps again.
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
from pathlib import Path

from clipft.errors import ConfigError

CHECKPOINTS = "checkpoints"
METRICS = "metrics.jsonl"
STATE = "trainer_state.json"
"""Written last inside a checkpoint: the step it holds."""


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


def checkpoints(run: Path) -> list[Path]:
    """Complete checkpoints of ``run``, oldest first."""
    folder = run / CHECKPOINTS
    if not folder.exists():
        return []
    found = [path for path in folder.glob("step-*") if path.name.split("-")[1].isdigit() and (path / STATE).is_file()]
    return sorted(found, key=_step_of)


def latest_checkpoint(run: Path) -> Path | None:
    complete = checkpoints(run)
    return complete[-1] if complete else None


def save_checkpoint(accelerator, run: Path, step: int, keep: int) -> Path:
    """Write ``checkpoints/step-N`` atomically: accelerate's ``save_state`` into ``.step-N.partial``,
    ``trainer_state.json`` last, everything fsynced, then one rename; then keep the newest ``keep``."""
    folder = run / CHECKPOINTS / f"step-{step:07d}"
    partial = folder.with_name(f".{folder.name}.partial")
    if accelerator.is_main_process and partial.exists():
        shutil.rmtree(partial)
    accelerator.wait_for_everyone()
    accelerator.save_state(str(partial))
    accelerator.wait_for_everyone()
    if accelerator.is_main_process:
        (partial / STATE).write_text(json.dumps({"step": step}) + "\n")
        _fsync_tree(partial)
        replaced = folder.with_name(f".{folder.name}.replaced")
        if folder.exists():  # the same step saved again (a stop right after a scheduled checkpoint)
            os.replace(folder, replaced)
        os.replace(partial, folder)
        _fsync_directory(folder.parent)
        if replaced.exists():
            shutil.rmtree(replaced)
        for old in checkpoints(run)[:-keep]:
            shutil.rmtree(old)
        for leftover in folder.parent.glob(".step-*"):  # partial folders of killed runs
            if leftover.name != partial.name:
                shutil.rmtree(leftover, ignore_errors=True)
    accelerator.wait_for_everyone()
    return folder


def trim_metrics(run: Path, step: int) -> None:
    """Drop metrics rows after ``step`` and a last line cut short (a run killed after its last checkpoint)."""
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
        if row.get("step", 0) <= step:
            kept.append(line)
    temporary = path.with_name(path.name + ".tmp")
    temporary.write_text("".join(kept))
    os.replace(temporary, path)


def _comparable(config: dict) -> dict:
    return {key: value for key, value in config.items() if key not in ("resume",)}


def prepare_run_folder(cfg) -> Path | None:
    """Check the run folder; return the checkpoint to resume from (or None). Never overwrites.

    On resume, metrics logged after that checkpoint are dropped (:func:`trim_metrics`).
    """
    import draccus

    from clipft.train.config import TrainConfig

    run = Path(cfg.output)
    saved_config = run / "config.yaml"
    if run.exists() and any(run.iterdir()) and not cfg.resume:
        raise ConfigError(f"{run} already holds a run; pass --resume to continue it, or choose another --output")
    if cfg.resume and saved_config.is_file():
        with saved_config.open() as stream:
            saved = draccus.load(TrainConfig, stream)
        if _comparable(dataclasses.asdict(saved)) != _comparable(dataclasses.asdict(cfg)):
            differing = [
                key
                for key, value in _comparable(dataclasses.asdict(cfg)).items()
                if dataclasses.asdict(saved).get(key) != value
            ]
            raise ConfigError(
                f"--resume: {run} was started with other settings ({', '.join(differing)}); "
                f"resume it with `clipft train {saved_config} --resume`"
            )
    if not cfg.resume:
        return None
    checkpoint = latest_checkpoint(run)
    trim_metrics(run, _step_of(checkpoint) if checkpoint is not None else 0)
    return checkpoint


def save_config(cfg, path: Path) -> None:
    """Write the resolved config (atomically: a killed run never leaves half a config.yaml)."""
    import draccus

    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_name(path.name + ".tmp")
    with temporary.open("w") as stream:
        stream.write(f"# Repeat: clipft train {path}   (continue it: add --resume)\n")
        draccus.dump(dataclasses.replace(cfg, resume=False), stream)
    os.replace(temporary, path)

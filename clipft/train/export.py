"""Export a trained model as an open_clip Hub folder, with its model card, and publish it.

``RUN/export`` holds ``open_clip_config.json`` and ``open_clip_model.safetensors`` (what plain
open_clip loads with ``create_model_and_transforms('local-dir:RUN/export')``, and with
``hf-hub:ORG/NAME`` once uploaded), plus ``clipft.json`` (tasks, prompts, accuracy), the
resolved ``config.yaml``, the training metrics and a ``README.md`` model card: the Jinja template
``model_cards/checkpoint.md`` rendered by huggingface_hub's ``ModelCard.from_template``, whose
``ModelCardData`` writes the Hub metadata header.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
from pathlib import Path

from clipft import __version__

MODEL_CARD_TEMPLATE = Path(__file__).resolve().parents[1] / "model_cards" / "checkpoint.md"
"""The checkpoint's card template: ``model_cards/checkpoint.md`` at the top of the repository."""
CARD_TAGS = ["clip", "clipft", "robotics", "metaworld"]


def export_run(model, model_config: dict, cfg, run: Path, tasks, accuracy: dict[str, float], signal_gains=None) -> Path:
    """Write ``run/export`` (atomically: a temporary folder renamed into place). ``signal_gains``: each
    task's signal size after / before ``cfg.signal_scale``'s offset, recorded in clipft.json."""
    import safetensors.torch
    from open_clip.push_to_hf_hub import save_config_for_hf

    from clipft.models import describe_source, image_crop_of
    from clipft.train.run_folder import METRICS, metrics_to_csv

    export = run / "export"
    staging = run / "export.tmp"
    if staging.exists():
        shutil.rmtree(staging)
    staging.mkdir(parents=True)
    state = {name: tensor.detach().cpu().contiguous() for name, tensor in model.state_dict().items()}
    safetensors.torch.save_file(state, staging / "open_clip_model.safetensors")
    save_config_for_hf(model, staging / "open_clip_config.json", model_config=model_config)
    info = {
        "clipft_version": __version__,
        "image_features": "unnormalised encode_image output; R_i = cos(h[t] - h[t-1], g_i)",
        "tasks": [{"name": task.name, "t1": task.t1, "t2": task.t2} for task in tasks],
        "held_out_text_accuracy": accuracy,
        "initialisation": describe_source(cfg.model),
        # [left, top, right, bottom] of the camera image the model was trained on ([] the whole image);
        # clipft's scorer applies it before the resize when this folder is loaded through local-dir:
        "image_crop": image_crop_of(cfg.model),
        "steps": cfg.steps,
    }
    if cfg.wise_ft < 1:  # WiSE-FT: the weights are a mix of the initial model's and the trained ones
        info["wise_ft"] = cfg.wise_ft
    if signal_gains is not None:  # the text features' offset that scales R1 - R2 (clipft.train.signal_scale)
        info["signal_scale"] = {"target": cfg.signal_scale, "gains": signal_gains}
    (staging / "clipft.json").write_text(json.dumps(info, indent=2) + "\n")
    shutil.copy(run / "config.yaml", staging / "config.yaml")
    if (run / METRICS).is_file():
        shutil.copy(run / METRICS, staging / METRICS)
        shutil.copy(metrics_to_csv(run), staging / "metrics.csv")
    parameters = sum(tensor.numel() for tensor in state.values())
    (staging / "README.md").write_text(render_model_card(cfg, model_config, tasks, accuracy, parameters, export))
    if export.exists():
        shutil.rmtree(export)
    staging.rename(export)
    return export


def render_model_card(
    cfg, model_config: dict, tasks, accuracy: dict[str, float], parameters: int, export: Path, evaluation: str = ""
) -> str:
    from huggingface_hub import ModelCard, ModelCardData

    from clipft.models import describe_source, image_crop_of

    vision = model_config.get("vision_cfg", {})
    image_size = vision.get("image_size", "?")
    config_text = json.dumps(dataclasses.asdict(cfg), indent=2)
    loss = "the paper's per-pair 2x2 feature-difference contrastive loss"
    if cfg.data.in_batch_negatives:
        loss = "feature differences against every prompt of the run (in-batch negatives, not the paper's loss)"
    pairs = str(cfg.pairs_per_step)
    if group := cfg.data.group_size:
        pairs = f"{cfg.pairs_per_step * (group - 1)} (every pair inside {2 * cfg.pairs_per_step // group} groups of {group} frames of one task)"
        loss += "; frame groups (`data.group_size`), not the paper's independent pairs"
    card = ModelCard.from_template(
        ModelCardData(library_name="open_clip", license="apache-2.0", tags=CARD_TAGS),
        template_path=str(MODEL_CARD_TEMPLATE),
        title=f"clipft {cfg.model.architecture.split(':')[-1].split('/')[-1]} fine-tuned on {len(tasks)} task(s)",
        export_path=str(export),
        architecture=cfg.model.architecture,
        initialisation=describe_source(cfg.model)
        + (
            f"; the weights are (1 - {cfg.wise_ft}) x that model's + {cfg.wise_ft} x the fine-tuned ones (WiSE-FT)"
            if cfg.wise_ft < 1
            else ""
        )
        + (
            f"; the text features carry a common offset that scales each task's R1 - R2 by {cfg.signal_scale}"
            " (`signal_scale`, clipft.json)"
            if cfg.signal_scale < 1
            else ""
        ),
        parameters=f"{parameters / 1e6:.1f}M",
        image_size=image_size,
        image_crop=(
            f"the camera image cropped to [left, top, right, bottom] = {crop} first"
            if (crop := image_crop_of(cfg.model))
            else "the whole camera image"
        ),
        steps=cfg.steps,
        pairs_per_step=pairs,
        learning_rate=cfg.learning_rate,
        seed=cfg.seed,
        loss=loss,
        datasets="\n".join(f"- `{source}`" for source in cfg.data.datasets),
        prompts="\n".join(f"| {task.name} | {task.t1} | {task.t2} |" for task in tasks),
        validation_pairs=cfg.data.validation_pairs,
        accuracy="\n".join(f"| {name} | {value:.3f} |" for name, value in accuracy.items()) or "| - | not measured |",
        evaluation=evaluation or "Closed-loop evaluation tables are added by `clipft eval` when they exist.",
        config=config_text,
    )
    return str(card).rstrip("\n") + "\n"


def publish(run: Path, repo_id: str, dry_run: bool = False, private: bool = False) -> list[str]:
    """Upload ``run/export`` to the Hub with huggingface_hub; return the files that go up."""
    export = run / "export" if (run / "export").is_dir() else run
    if not (export / "open_clip_config.json").is_file():
        raise FileNotFoundError(f"{run}: no exported model (export/open_clip_config.json); finish the run first")
    files = sorted(str(path.relative_to(export)) for path in export.rglob("*") if path.is_file())
    if dry_run:
        return files
    from huggingface_hub import HfApi

    api = HfApi()
    api.create_repo(repo_id=repo_id, repo_type="model", private=private, exist_ok=True)
    api.upload_folder(
        repo_id=repo_id, folder_path=str(export), repo_type="model", commit_message=f"clipft {__version__} export"
    )
    return files


EVALUATIONS = "evaluations"


def attach_evaluation(export: Path, name: str, table: str, command: str) -> Path:
    """Record an evaluation of an exported model beside it and in its model card.

    The tables go to ``export/evaluations/<name>.md``; the card's "Evaluation" section then lists
    every recorded evaluation (the newest of each name), so ``clipft publish`` uploads them.
    """
    folder = export / EVALUATIONS
    folder.mkdir(exist_ok=True)
    path = folder / f"{name}.md"
    path.write_text(f"Command: `{command}`\n\n{table}")
    card_path = export / "README.md"
    if card_path.is_file():
        card = card_path.read_text()
        start = card.find("\n## Evaluation\n")
        end = card.find("\n## ", start + 1) if start >= 0 else -1
        if start >= 0 and end >= 0:
            sections = []
            for recorded in sorted(folder.glob("*.md")):
                body = recorded.read_text().replace("\n### ", "\n#### ")
                sections.append(f"### {recorded.stem}\n\n{body.strip()}\n")
            card = card[: start + len("\n## Evaluation\n")] + "\n" + "\n".join(sections) + card[end:]
            card_path.write_text(card)
    return path

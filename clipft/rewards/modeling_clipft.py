"""The ``clipft`` reward model of LeRobot: a clipft export scoring the change from one frame to the next.

``compute_reward(batch)`` returns, for every frame of the batch, the paper's signal
R1 - R2 = cos(h[t] - h[t-1], g1) - cos(h[t] - h[t-1], g2) of the frame against the frame before it
(h image features, g1/g2 those of the texts T1/T2): the per-frame ``signal`` column of
``clipft score``, computed by the same preprocessing (``clipft.preprocess``) and scoring
(``clipft.scoring``) code. An episode's progress is its sum. The frame pair comes from LeRobot's delta
indices: a dataset built with ``delta_timestamps`` from ``observation_delta_indices`` ([-1, 0]) gives
``observation.image`` as (B, 2, C, H, W) and ``observation.image_is_pad``; an episode's first frame,
whose frame before is padding, gets 0 (``clipft score`` leaves its signal empty and starts its
progress at 0).

The model is not trainable through ``lerobot-train`` (no ``forward``): the paper's loss needs random
pairs of frames of a task labelled by which one is nearer the goal, and lerobot-train's batches are
windows at fixed offsets within an episode; ``clipft train`` trains it (docs/score.md).
"""

from __future__ import annotations

import json
import tempfile
from importlib.resources import files
from pathlib import Path

import torch
from huggingface_hub.constants import CONFIG_NAME, SAFETENSORS_SINGLE_FILE
from lerobot.rewards.pretrained import PreTrainedRewardModel

from clipft.preprocess import image_statistics, normalise_images, preprocess_pixels
from clipft.rewards.configuration_clipft import CLIPFT_REWARD_TYPE, ClipftConfig
from clipft.scoring import similarity_difference

OPEN_CLIP_CONFIG = "open_clip_config.json"
OPEN_CLIP_WEIGHTS = "open_clip_model.safetensors"
CLIPFT_INFO = "clipft.json"
CARD_TEMPLATE = "reward_model.md"
"""The reward model's card in ``model_cards/`` (LeRobot's reward-model template, filled in for clipft)."""


class ClipftRewardModel(PreTrainedRewardModel):
    """An open_clip model fine-tuned by clipft and the texts of one task: one reward (R1 - R2) per frame."""

    config_class = ClipftConfig
    name = CLIPFT_REWARD_TYPE

    def __init__(self, config: ClipftConfig, **kwargs) -> None:
        super().__init__(config)
        if not config.open_clip_config:
            raise ValueError(
                "clipft reward: no architecture in the config; build the model from a clipft export with "
                "make_reward_model(make_reward_model_config('clipft', pretrained_path=EXPORT))"
            )
        if not (config.t1.strip() and config.t2.strip()):
            raise ValueError("clipft reward: no texts; give task=NAME or t1/t2 in the config")
        import open_clip

        with tempfile.TemporaryDirectory() as folder:  # open_clip builds architectures from a folder's config
            (Path(folder) / OPEN_CLIP_CONFIG).write_text(json.dumps(config.open_clip_config))
            self.model = open_clip.create_model(f"local-dir:{folder}", load_weights=False)
            tokenizer = open_clip.get_tokenizer(f"local-dir:{folder}")
        size = self.model.visual.image_size
        self.image_size = int(size[0] if isinstance(size, tuple | list) else size)
        mean, std = image_statistics(self.model)
        self.register_buffer("image_mean", mean, persistent=False)
        self.register_buffer("image_std", std, persistent=False)
        self.register_buffer("text_tokens", tokenizer([config.t1.strip(), config.t2.strip()]), persistent=False)

    @torch.no_grad()
    def compute_reward(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        """(B,) R1 - R2 of each frame against the frame before it; 0 where that frame is padding.

        ``batch[image_key]``: (B, 2, C, H, W), the frame before then the frame, float in [0, 1] (as
        LeRobot's datasets give images) or uint8; any size: each is cropped and resized to the model's
        input as in training.
        """
        key = self.config.image_key
        if key not in batch:
            raise KeyError(f"clipft reward: the batch has no {key!r} (keys: {', '.join(batch)})")
        frames = batch[key]
        if frames.dim() != 5 or frames.shape[1] != 2 or frames.shape[2] != 3:
            raise ValueError(
                f"clipft reward: {key} must be (B, 2, 3, H, W), the frame before and the frame (a dataset with "
                f"delta_timestamps from observation_delta_indices [-1, 0]), got {tuple(frames.shape)}"
            )
        if frames.dtype != torch.uint8:
            frames = (frames.float() * 255.0).round().clamp(0, 255).to(torch.uint8)
        count = frames.shape[0]
        pixels = preprocess_pixels(frames.flatten(0, 1).cpu(), self.image_size, self.config.image_crop or None)
        device = self.image_mean.device
        inputs = normalise_images(pixels, self.image_mean.cpu(), self.image_std.cpu()).to(device)
        features = self.model.encode_image(inputs).float().view(count, 2, -1)
        texts = self.model.encode_text(self.text_tokens).float()
        reward = similarity_difference(features[:, 1], features[:, 0], texts)
        padding = batch.get(f"{key}_is_pad")
        if padding is not None:
            reward = torch.where(padding[:, 0].to(reward.device).bool(), torch.zeros_like(reward), reward)
        return reward

    def _save_pretrained(self, save_directory: Path) -> None:
        """LeRobot's config.json and model.safetensors, and the model card as README.md."""
        super()._save_pretrained(save_directory)
        dataset = self.config.export_info.get("datasets") or None
        card = self.generate_model_card(dataset, self.config.type, self.config.license, self.config.tags)
        card.save(str(save_directory / "README.md"))

    def generate_model_card(self, dataset_repo_id, model_type: str, license: str | None, tags: list[str] | None):
        """The card of ``model_cards/reward_model.md`` (LeRobot's reward-model template, clipft's parts
        filled in), rendered by huggingface_hub's ``ModelCard.from_template``."""
        from huggingface_hub import ModelCard, ModelCardData

        info = self.config.export_info
        card_data = ModelCardData(
            license=license or "apache-2.0",
            library_name="lerobot",
            pipeline_tag="robotics",
            tags=sorted(set(tags or []) | {"robotics", "lerobot", "reward-model", model_type, "clip"}),
            model_name=model_type,
            datasets=dataset_repo_id,
        )
        template = files("clipft").joinpath("model_cards", CARD_TEMPLATE).read_text(encoding="utf-8")
        accuracy = info.get("held_out_text_accuracy") or {}
        card = ModelCard.from_template(
            card_data,
            template_str=template,
            t1=self.config.t1,
            t2=self.config.t2,
            architecture=self.config.open_clip_config.get("model_cfg", {}).get("vision_cfg", {}),
            image_size=self.image_size,
            image_crop=self.config.image_crop,
            tasks=info.get("tasks", []),
            accuracy=accuracy,
            initialisation=info.get("initialisation", "unknown"),
            steps=info.get("steps"),
        )
        return card  # LeRobot's own also calls card.validate(), which asks the Hub: not offline

    @classmethod
    def from_pretrained(
        cls,
        pretrained_name_or_path: str | Path,
        *,
        config: ClipftConfig | None = None,
        force_download: bool = False,
        resume_download: bool | None = None,
        proxies: dict | None = None,
        token: str | bool | None = None,
        cache_dir: str | Path | None = None,
        local_files_only: bool = False,
        revision: str | None = None,
        strict: bool = True,
        **kwargs,
    ) -> ClipftRewardModel:
        """From a clipft export (open_clip_config.json + open_clip_model.safetensors) or a folder that
        ``save_pretrained`` wrote (config.json + model.safetensors): a local folder or a Hub repo id."""
        from safetensors.torch import load_model

        folder = _local_folder(
            pretrained_name_or_path, revision, cache_dir, force_download, token, local_files_only, proxies
        )
        if (folder / CONFIG_NAME).is_file() and (folder / SAFETENSORS_SINGLE_FILE).is_file():
            from lerobot.configs.rewards import RewardModelConfig

            saved = RewardModelConfig.from_pretrained(folder)  # the saved "type" picks the config class
            if not isinstance(saved, ClipftConfig):
                raise ValueError(f"clipft reward: {pretrained_name_or_path} holds a {saved.type!r} reward model")
            config = _merged(config, saved, str(pretrained_name_or_path))
            model = cls(config)
            load_model(model, str(folder / SAFETENSORS_SINGLE_FILE), strict=strict)
        elif (folder / OPEN_CLIP_CONFIG).is_file() and (folder / OPEN_CLIP_WEIGHTS).is_file():
            import open_clip

            info = json.loads((folder / CLIPFT_INFO).read_text()) if (folder / CLIPFT_INFO).is_file() else {}
            config = config or ClipftConfig(pretrained_path=str(pretrained_name_or_path))
            config.open_clip_config = json.loads((folder / OPEN_CLIP_CONFIG).read_text())
            config.image_crop = list(info.get("image_crop", []))
            config.export_info = info
            _resolve_texts(config, info)
            model = cls(config)
            open_clip.load_checkpoint(model.model, str(folder / OPEN_CLIP_WEIGHTS), strict=True)
        else:
            raise FileNotFoundError(
                f"clipft reward: {pretrained_name_or_path} is neither a clipft export ({OPEN_CLIP_CONFIG} and "
                f"{OPEN_CLIP_WEIGHTS}) nor a saved reward model ({CONFIG_NAME} and {SAFETENSORS_SINGLE_FILE})"
            )
        model.to(config.device or "cpu")
        model.eval()
        return model


def _local_folder(source, revision, cache_dir, force_download, token, local_files_only, proxies) -> Path:
    """``source`` itself if it is a folder, else the Hub repo's files (huggingface_hub's snapshot cache)."""
    if Path(source).is_dir():
        return Path(source)
    from huggingface_hub import snapshot_download

    try:
        return Path(
            snapshot_download(
                repo_id=str(source),
                revision=revision,
                cache_dir=cache_dir,
                force_download=force_download,
                token=token,
                local_files_only=local_files_only,
                proxies=proxies,
                allow_patterns=["*.json", "*.safetensors", "README.md"],
            )
        )
    except Exception as error:  # not a folder, and the Hub cannot give it (offline, no such repo, ...)
        raise FileNotFoundError(
            f"clipft reward: {source} is not a folder, and the Hub repo could not be read "
            f"({type(error).__name__}: {str(error).splitlines()[0] if str(error) else ''})"
        ) from error


def _resolve_texts(config: ClipftConfig, info: dict) -> None:
    """Fill config.t1/t2: given, else ``task`` in the export's tasks or clipft's table, else the export's one task."""
    if bool(config.t1.strip()) != bool(config.t2.strip()):
        raise ValueError("clipft reward: give both t1 and t2 (the instruction and its opposite), or neither")
    if config.t1.strip():
        if config.t1.strip() == config.t2.strip():
            raise ValueError(f"clipft reward: t1 and t2 must differ (got {config.t1!r} twice)")
        return
    tasks = {task["name"]: (task["t1"], task["t2"]) for task in info.get("tasks", [])}
    if config.task:
        if config.task not in tasks:
            from clipft.tasks import TASKS

            if config.task not in TASKS:
                raise ValueError(
                    f"clipft reward: unknown task {config.task!r}; the export's tasks: {', '.join(tasks) or 'none'}; "
                    f"clipft's: {', '.join(TASKS)} (or give t1/t2)"
                )
            tasks[config.task] = (TASKS[config.task].t1, TASKS[config.task].t2)
        config.t1, config.t2 = tasks[config.task]
    elif len(tasks) == 1:
        config.task, (config.t1, config.t2) = next(iter(tasks.items()))
    else:
        raise ValueError(
            f"clipft reward: the export was trained on {len(tasks)} tasks ({', '.join(tasks) or 'none recorded'}); "
            "choose one with task=NAME, or give t1/t2"
        )


def _merged(config: ClipftConfig | None, saved: ClipftConfig, source: str) -> ClipftConfig:
    """The caller's config (if any) completed by a saved one: its architecture, crop and export record,
    and its texts unless the caller chose a task or texts."""
    if config is None:
        saved.pretrained_path = source
        return saved
    config.open_clip_config = config.open_clip_config or saved.open_clip_config
    config.image_crop = config.image_crop or saved.image_crop
    config.export_info = config.export_info or saved.export_info
    if not config.t1.strip() and not config.task:
        config.task, config.t1, config.t2 = saved.task, saved.t1, saved.t2
    _resolve_texts(config, config.export_info)
    return config

"""Loading open_clip models the way every clipft command does (training, evaluation, export).

``pretrained`` may be an open_clip tag (``openai``; downloaded where the Hub is reachable), an
``hf-hub:ORG/NAME`` id, a ``local-dir:DIR`` folder (open_clip's Hub layout), a local checkpoint
file (``.pt``/``.bin``/``.safetensors`` state dict), or empty for random initialisation. The
project's own small architectures are JSON files in ``clipft/model_configs`` registered with
``open_clip.add_model_config``, exactly like open_clip's built-ins.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from clipft.errors import ModelError
from clipft.preprocess import check_crop

MODEL_CONFIG_DIR = Path(__file__).parent / "model_configs"
SCHEMAS = ("hf-hub:", "local-dir:")


@dataclass
class ModelConfig:
    """Which open_clip model to fine-tune, from which weights, and which parts to train."""

    architecture: str = "clipft-tiny-p16-112"
    """open_clip architecture name (ViT-B-32, ...) or one of clipft's: clipft-tiny-p16-112, clipft-tiny-p16-160, clipft-tiny-p32-224."""
    pretrained: str = ""
    """Initial weights: an open_clip tag (openai), hf-hub:ORG/NAME, local-dir:DIR, a checkpoint file, or empty for random init."""
    lock_image: bool = False
    """Freeze the image tower (except its last ``image_unlocked_groups`` layer groups)."""
    image_unlocked_groups: int = 0
    """With lock_image: number of final layer groups of the image tower left trainable."""
    lock_text: bool = False
    """Freeze the text tower (except its last ``text_unlocked_layers`` layers)."""
    text_unlocked_layers: int = 0
    """With lock_text: number of final text transformer layers left trainable."""
    image_crop: list[int] = field(default_factory=list)
    """[left, top, right, bottom]: the region of the camera image (in its pixels) the model sees,
    cropped before the resize to the model's input (not the paper's: a crop to the workspace gives
    the objects more of the model's pixels). Empty: the whole image, or the crop a clipft export
    loaded through ``local-dir:`` was trained with (its clipft.json records it)."""

    def validate(self) -> None:
        register_model_configs()
        import open_clip

        if not self.architecture.startswith(SCHEMAS) and self.architecture not in open_clip.list_models():
            known = ", ".join(
                name for name in open_clip.list_models() if name.startswith(("clipft", "ViT-B", "ViT-L", "RN50"))
            )
            raise ModelError(
                f"model.architecture {self.architecture!r} is not an open_clip architecture; e.g. {known} "
                f"(all: open_clip.list_models()), or hf-hub:ORG/NAME / local-dir:DIR"
            )
        check_activation(self.architecture, self.pretrained)
        if self.image_unlocked_groups < 0 or self.text_unlocked_layers < 0:
            raise ModelError("model.image_unlocked_groups and model.text_unlocked_layers must be >= 0")
        if self.image_crop:
            check_crop(self.image_crop)


def check_activation(architecture: str, pretrained: str) -> None:
    """A ModelError when an open_clip tag's weights were trained with another activation than the
    architecture builds: open_clip only warns, and OpenAI's CLIP weights (QuickGELU) in a GELU model give
    other features than OpenAI's model. The fix is the architecture's ``-quickgelu`` twin (or the reverse)."""
    import open_clip
    from open_clip.pretrained import get_pretrained_cfg

    if not pretrained or architecture.startswith(SCHEMAS) or pretrained.startswith(SCHEMAS):
        return
    base = architecture.removesuffix("-quickgelu")
    tag = get_pretrained_cfg(architecture, pretrained)
    if not tag:  # open_clip may list a GELU tag under the base name only
        tag = get_pretrained_cfg(base if base != architecture else f"{base}-quickgelu", pretrained)
    if not tag:
        return
    wanted = bool(tag.get("quick_gelu", False))
    built = bool((open_clip.get_model_config(architecture) or {}).get("quick_gelu", False))
    if wanted != built:
        twin = f"{base}-quickgelu" if wanted else base
        raise ModelError(
            f"model.pretrained {pretrained!r}: these {architecture} weights were trained with "
            f"{'QuickGELU' if wanted else 'GELU'}, but architecture {architecture!r} builds "
            f"{'QuickGELU' if built else 'GELU'}; use --model.architecture {twin} (a local copy of the weights "
            "loads into it with --model.pretrained=FILE)"
        )


def image_crop_of(config: ModelConfig) -> list[int]:
    """The crop the model's images get: the config's, else the one its ``local-dir:`` export recorded."""
    import json

    if config.image_crop:
        return list(config.image_crop)
    for source in (config.architecture, config.pretrained):
        if source.startswith("local-dir:"):
            info = Path(source[len("local-dir:") :]) / "clipft.json"
            if info.is_file():
                return list(json.loads(info.read_text()).get("image_crop", []))
    return []


_registered = False


def register_model_configs() -> None:
    """Register clipft's architectures with open_clip (idempotent)."""
    global _registered
    if not _registered:
        import open_clip

        open_clip.add_model_config(MODEL_CONFIG_DIR)
        _registered = True


def describe_source(config: ModelConfig) -> str:
    """Human-readable initialisation, for logs and model cards."""
    if config.architecture.startswith(SCHEMAS):
        return config.architecture
    return (
        f"{config.architecture} from {config.pretrained}"
        if config.pretrained
        else f"{config.architecture}, random initialisation"
    )


def load_model(config: ModelConfig):
    """Create the model; return ``(model, model_config_dict, image_size, tokenizer)``.

    Raises ModelError before any training for an unknown architecture, a missing or
    mismatched checkpoint, or a tag that cannot be downloaded (with how to pass a file instead).
    """
    register_model_configs()
    import open_clip

    config.validate()
    name, pretrained = config.architecture, config.pretrained or None
    if pretrained and pretrained.startswith(SCHEMAS):
        name, pretrained = pretrained, None  # open_clip reads architecture and weights from the source
    if name.startswith("local-dir:") and not (Path(name[len("local-dir:") :]) / "open_clip_config.json").is_file():
        raise ModelError(f"{name}: no open_clip_config.json in that folder (expected open_clip's Hub layout)")
    if pretrained and not name.startswith(SCHEMAS):
        tags = open_clip.list_pretrained_tags_by_model(name)
        if pretrained not in tags and not Path(pretrained).is_file():
            raise ModelError(
                f"model.pretrained {pretrained!r} is neither a checkpoint file nor an open_clip tag of {name} "
                f"(tags: {', '.join(tags) or 'none'})"
            )
    try:
        model = open_clip.create_model(name, pretrained=pretrained)
    except RuntimeError as error:
        message = str(error)
        if "download" in message.lower() or "connect" in message.lower():
            raise ModelError(
                f"could not download weights for {name} pretrained={pretrained!r} ({message.splitlines()[0]}). "
                "Without Hub access pass a local file: --model.pretrained=/path/to/open_clip_pytorch_model.bin "
                "or --model.pretrained=local-dir:/path/to/folder"
            ) from error
        raise ModelError(f"cannot load {pretrained or name} into {name}: {message.splitlines()[0]}") from error
    except (OSError, ValueError) as error:
        raise ModelError(f"cannot load model {name} (pretrained={pretrained!r}): {error}") from error
    if config.lock_image:
        model.lock_image_tower(unlocked_groups=config.image_unlocked_groups)
    if config.lock_text:
        model.lock_text_tower(unlocked_layers=config.text_unlocked_layers)
    model_config = architecture_config(name)
    image_size = model.visual.image_size
    image_size = image_size[0] if isinstance(image_size, tuple | list) else int(image_size)
    tokenizer = open_clip.get_tokenizer(name)
    return model, model_config, image_size, tokenizer


def architecture_config(name: str) -> dict:
    """The open_clip architecture dict of ``name`` (what ``open_clip_config.json`` stores as model_cfg)."""
    import json

    import open_clip

    if name.startswith("local-dir:"):
        return json.loads((Path(name[len("local-dir:") :]) / "open_clip_config.json").read_text())["model_cfg"]
    if name.startswith("hf-hub:"):
        from open_clip.factory import _get_hf_config

        return _get_hf_config(name[len("hf-hub:") :])["model_cfg"]
    return open_clip.get_model_config(name)

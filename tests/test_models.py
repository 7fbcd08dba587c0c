"""Model loading: clipft's architectures, local checkpoints written here, and clear errors."""

import pytest
import torch

from clipft.errors import ModelError
from clipft.models import ModelConfig, load_model


def test_tiny_architectures_are_registered_with_open_clip():
    for name, size in (
        ("clipft-tiny-p16-112", 112),
        ("clipft-tiny-p32-224", 224),
        ("clipft-tiny-p16-160", 160),
    ):
        model, config, image_size, tokenizer = load_model(ModelConfig(architecture=name))
        parameters = sum(parameter.numel() for parameter in model.parameters())
        assert 7e6 < parameters < 10e6 and image_size == size and config["embed_dim"] == 128
        assert tokenizer(["open a drawer"]).shape == (1, 77)
    import open_clip

    clipft_architectures = sorted(name for name in open_clip.list_models() if name.startswith("clipft"))
    assert clipft_architectures == ["clipft-tiny-p16-112", "clipft-tiny-p16-160", "clipft-tiny-p32-224"]


@pytest.mark.parametrize("suffix", [".pt", ".safetensors"])
def test_local_checkpoint_file_round_trip(tmp_path, suffix):
    torch.manual_seed(3)
    model, *_ = load_model(ModelConfig())
    path = tmp_path / f"weights{suffix}"
    if suffix == ".pt":
        torch.save(model.state_dict(), path)
    else:
        from safetensors.torch import save_file

        save_file({key: value.contiguous() for key, value in model.state_dict().items()}, path)
    loaded, *_ = load_model(ModelConfig(pretrained=str(path)))
    for (name, expected), actual in zip(model.state_dict().items(), loaded.state_dict().values(), strict=True):
        torch.testing.assert_close(actual, expected, msg=name)


def test_locking_freezes_the_towers():
    model, *_ = load_model(ModelConfig(lock_image=True, lock_text=True, text_unlocked_layers=1))
    assert not any(parameter.requires_grad for parameter in model.visual.parameters())
    trainable_text = [
        name
        for name, parameter in model.named_parameters()
        if parameter.requires_grad and not name.startswith("visual")
    ]
    assert trainable_text and all(
        "resblocks.3" in name or "ln_final" in name or "text_projection" in name or "logit" in name
        for name in trainable_text
    )


def test_undownloadable_tag_says_how_to_pass_a_file():
    with pytest.raises(ModelError, match="--model.pretrained=/path/to"):
        load_model(ModelConfig(architecture="ViT-B-32-quickgelu", pretrained="openai"))


def test_openai_weights_need_the_quickgelu_architecture():
    """OpenAI's CLIP was trained with QuickGELU; open_clip's ViT-B-32 builds GELU and only warns."""
    with pytest.raises(ModelError, match="trained with QuickGELU.*use --model.architecture ViT-B-32-quickgelu"):
        ModelConfig(architecture="ViT-B-32", pretrained="openai").validate()
    with pytest.raises(ModelError, match="trained with GELU.*use --model.architecture ViT-B-32 "):
        ModelConfig(architecture="ViT-B-32-quickgelu", pretrained="laion2b_s34b_b79k").validate()
    ModelConfig(architecture="ViT-B-32", pretrained="laion2b_s34b_b79k").validate()


def test_local_dir_without_config(tmp_path):
    with pytest.raises(ModelError, match="open_clip_config.json"):
        load_model(ModelConfig(pretrained=f"local-dir:{tmp_path}"))

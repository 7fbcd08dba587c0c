"""The paper's ViT-B/32 path end to end: recipes/multitask.yaml from a local open_clip checkpoint file, as a
user passes downloaded openai weights (--model.pretrained=FILE), a few bf16 steps through accelerate, the
export, and one short closed-loop trial scored by it."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch
from conftest import Progress

pytestmark = pytest.mark.metaworld
REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def openai_like_file(tmp_path_factory) -> Path:
    """A randomly initialised ViT-B-32-quickgelu saved as open_clip saves the Hub's
    ``open_clip_pytorch_model.bin`` (``save_for_hf``: ``torch.save(model.state_dict())``), the file the
    ``openai`` tag downloads from timm/vit_base_patch32_clip_224.openai."""
    import open_clip

    torch.manual_seed(0)
    model = open_clip.create_model("ViT-B-32-quickgelu")
    path = tmp_path_factory.mktemp("weights") / "open_clip_pytorch_model.bin"
    torch.save(model.state_dict(), path)
    return path


@pytest.fixture
def fresh_accelerate_state():
    """accelerate keeps one process-wide state, fixed by the first Accelerator (mixed_precision 'no' in the
    suite's other trainings): reset it around this bf16 run, as a new process would start."""
    from accelerate.state import AcceleratorState

    AcceleratorState._reset_state(reset_partial_state=True)
    yield
    AcceleratorState._reset_state(reset_partial_state=True)


def test_the_multitask_recipe_trains_from_a_local_checkpoint_file_exports_and_scores(
    tmp_path, openai_like_file, fresh_accelerate_state
):
    import open_clip
    from safetensors.torch import load_file

    from clipft.cli import main
    from clipft.collect.collector import collect
    from clipft.collect.config import CollectConfig

    torch.set_num_threads(1)
    data = tmp_path / "data"
    collect(
        CollectConfig(task="drawer-open", samples=60, output=str(data), image_size=64, episode_steps=100, workers=1),
        progress_factory=Progress(),
    )
    run = tmp_path / "run"
    argv = [
        "train",
        str(REPO / "recipes" / "multitask.yaml"),
        f"--model.pretrained={openai_like_file}",
        f"--data.datasets=[{data / 'drawer-open'}]",
        "--data.validation_fraction=0.5",
        "--data.validation_pairs=4",
        "--steps=2",
        "--pairs_per_step=2",
        "--warmup_steps=1",
        "--eval_every=2",
        "--log_every=1",
        "--mixed_precision=bf16",
        "--cpu=true",
        "--threads=1",
        f"--output={run}",
    ]
    assert main(argv) == 0
    export = run / "export"
    config = json.loads((export / "open_clip_config.json").read_text())["model_cfg"]
    assert config["quick_gelu"] and config["vision_cfg"]["patch_size"] == 32 and config["embed_dim"] == 512
    trained = load_file(export / "open_clip_model.safetensors")
    initial = torch.load(openai_like_file, weights_only=True)
    assert trained.keys() == initial.keys() and all(trained[key].dtype == torch.float32 for key in trained)
    changes = {key: float((trained[key] - initial[key]).abs().max()) for key in trained}
    assert max(changes.values()) < 1e-3 < float(initial["positional_embedding"].abs().max())  # the file's weights ...
    assert changes["visual.proj"] > 0 and changes["text_projection"] > 0  # ... fine-tuned (lr 1e-5, 2 steps)
    metrics = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]
    assert any("accuracy/drawer-open" in row for row in metrics)
    assert str(openai_like_file) in (export / "README.md").read_text()
    model = open_clip.create_model(f"local-dir:{export}")
    assert model.visual.transformer.width == 768  # plain open_clip reads the export

    suite = tmp_path / "suite.yaml"
    suite.write_text(
        "tasks: drawer-open\ntrials: 1\nsteps: 3\nsubsteps: 2\nimage_size: 64\nthreads: 1\nscorers:\n"
        f"- {{name: ViT-B/32, kind: clip, model: {{architecture: ViT-B-32-quickgelu, pretrained: 'local-dir:{export}'}}}}\n"
    )
    assert main(["eval", str(suite), "--output", str(tmp_path / "eval")]) == 0
    (record,) = [json.loads(line) for line in (tmp_path / "eval" / "episodes.jsonl").read_text().splitlines()]
    assert record["scorer"] == "ViT-B/32" and record["steps"] == 3 and len(record["distance"]) == 4
    assert "ViT-B/32" in (export / "evaluations" / "eval.md").read_text()

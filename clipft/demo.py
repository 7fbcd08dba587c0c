"""``clipft demo``: the whole pipeline on an embedded default, each stage resumable.

The default (``--task box-rearrangement``): collect the box twin's 4,000 samples -> a held-out set
(another seed) -> train the tiny model from scratch for a few minutes -> evaluate it with the paper's
controller beside the Goal oracle, the signal-free controller, its own signal with a random sign and
noise: a task where the signal's sign is what moves the box, so the model's lead over its random
sign shows what the fine-tuning is worth. ``--task drawer-open``: the earlier MetaWorld demo
(3,000 samples, the controller's own moves and tie pairs), whose outputs docs/score.md uses; there
a signal's size, not its sign, does the task. Every stage runs with ``--resume``, so an interrupted
demo continues where it stopped and a finished one only reprints.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from importlib import resources

from clipft.errors import ConfigError

BOX_STAGES = (
    ("collect the training data (the box twin, 4,000 samples)", ["collect", "{datasets}/demo-box.yaml", "--resume"]),
    (
        "collect held-out data (seed 2000: other starts)",
        [
            "collect",
            "{datasets}/demo-box.yaml",
            "--resume",
            "--seed=2000",
            "--samples=400",
            "--output=outputs/demo-box/heldout",
        ],
    ),
    ("train the tiny model from scratch", ["train", "{recipes}/demo-box.yaml", "--resume"]),
    ("evaluate: success (Table 7) and text accuracy (Table 8)", ["eval", "{eval}/demo-box.yaml", "--resume"]),
)

DRAWER_STAGES = (
    ("collect the training data", ["collect", "{datasets}/demo.yaml", "--resume"]),
    (
        "collect held-out data (MT1 seed 2000: other variations)",
        [
            "collect",
            "{datasets}/demo.yaml",
            "--resume",
            "--seed=2000",
            "--samples=400",
            "--output=outputs/demo/heldout",
        ],
    ),
    (
        "record the controller's own moves (Goal and no-signal trials, MT1 seed 3000)",
        ["collect-moves", "{datasets}/demo-moves.yaml", "--resume"],
    ),
    (
        "record held-out controller moves (MT1 seed 4000)",
        ["collect-moves", "{datasets}/demo-moves-heldout.yaml", "--resume"],
    ),
    ("train the tiny model from scratch, with tie pairs", ["train", "{recipes}/demo.yaml", "--resume"]),
    ("evaluate: success (Table 4) and text accuracy (Table 5)", ["eval", "{eval}/demo.yaml", "--resume"]),
)

DEMOS = {"box-rearrangement": (BOX_STAGES, "outputs/demo-box"), "drawer-open": (DRAWER_STAGES, "outputs/demo")}
"""Each demo's stages and where its outputs go."""


def spec_folders() -> dict[str, str]:
    """The repository's datasets/, recipes/ and eval/ folders (the demos' YAML files)."""
    from pathlib import Path

    root = Path(str(resources.files("clipft"))).parent
    folders = {name: root / name for name in ("datasets", "recipes", "eval")}
    specs = {argv[1].format(**folders) for stages, _ in DEMOS.values() for _, argv in stages}  # each stage's YAML
    missing = sorted(spec for spec in specs if not Path(spec).is_file())
    if missing:
        raise FileNotFoundError(
            f"the demo's specs are missing ({', '.join(missing)}); run clipft demo from a clone of the repository"
        )
    return {name: str(folder) for name, folder in folders.items()}


@dataclass
class DemoConfig:
    """The whole pipeline on a small default: collect, train the tiny model, evaluate.

    It runs datasets/demo-box.yaml, recipes/demo-box.yaml and eval/demo-box.yaml (the box twin), or with
    --task drawer-open datasets/demo.yaml, the moves, recipes/demo.yaml and eval/demo.yaml; run again it
    continues where it stopped.

    Example: clipft demo
    """

    task: str = "box-rearrangement"
    """box-rearrangement (the default: the sign of the signal moves the box) or drawer-open (the earlier
    MetaWorld demo, outputs in outputs/demo, which docs/score.md's examples use)."""

    def validate(self) -> None:
        if self.task not in DEMOS:
            raise ConfigError(f"--task must be one of {', '.join(DEMOS)}, got {self.task!r}")


def run_demo(main, config: DemoConfig | None = None) -> int:
    config = config or DemoConfig()
    config.validate()
    stages, outputs = DEMOS[config.task]
    folders = spec_folders()
    start = time.perf_counter()
    for number, (title, template) in enumerate(stages, 1):
        argv = [part.format(**folders) for part in template]
        print(f"\n== demo {number}/{len(stages)}: {title}\n$ clipft {' '.join(argv)}", flush=True)
        code = main(argv)
        if code != 0:
            print(f"demo stopped at stage {number} (exit {code}); run it again to continue")
            return code
    print(f"\ndemo finished in {(time.perf_counter() - start) / 60:.1f} min; outputs in {outputs}")
    return 0

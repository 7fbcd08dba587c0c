"""``clipft demo``: the whole pipeline on an embedded default, each stage resumable.

collect (drawer-open, 3,000 samples) -> collect a held-out set (other MT1 seed) -> record the
controller's own moves and a held-out set of them -> train the tiny model for a few minutes, its
R1 - R2 driven to 0 on moves of the arm alone (tie pairs) -> evaluate it with the paper's
controller beside the Goal oracle, the signal-free controller and its own signal with a random
sign, printing the success, text accuracy and move signal tables. Every stage runs with
``--resume``, so an interrupted demo continues where it stopped and a finished one only reprints.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from importlib import resources

STAGES = (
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


def spec_folders() -> dict[str, str]:
    """The repository's datasets/, recipes/ and eval/ folders (the demo's YAML files)."""
    from pathlib import Path

    root = Path(str(resources.files("clipft"))).parent
    folders = {name: root / name for name in ("datasets", "recipes", "eval")}
    missing = [str(folder / "demo.yaml") for folder in folders.values() if not (folder / "demo.yaml").is_file()]
    if missing:
        raise FileNotFoundError(
            f"the demo's specs are missing ({', '.join(missing)}); run clipft demo from a clone of the repository"
        )
    return {name: str(folder) for name, folder in folders.items()}


@dataclass
class DemoConfig:
    """The whole pipeline on a small default: collect, record moves, train the tiny model, evaluate.

    It has no options: it runs datasets/demo.yaml, recipes/demo.yaml and eval/demo.yaml, and run
    again it continues where it stopped.

    Example: clipft demo
    """


def run_demo(main) -> int:
    folders = spec_folders()
    start = time.perf_counter()
    for number, (title, template) in enumerate(STAGES, 1):
        argv = [part.format(**folders) for part in template]
        print(f"\n== demo {number}/{len(STAGES)}: {title}\n$ clipft {' '.join(argv)}", flush=True)
        code = main(argv)
        if code != 0:
            print(f"demo stopped at stage {number} (exit {code}); run it again to continue")
            return code
    print(f"\ndemo finished in {(time.perf_counter() - start) / 60:.1f} min; outputs in outputs/demo")
    return 0

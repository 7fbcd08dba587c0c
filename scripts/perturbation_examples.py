"""Example images of every perturbation kind at every level (``clipft eval --perturbation.*``), no model needed.

Renders one task's first evaluation trial (its variation and perturbation seed, as ``clipft eval --seed``
draws them) from the suite's camera, once per kind and level, and writes ``<kind>-<level>.png``, one
``grid.png`` (a row per kind: off, low, middle, high) and ``summary.json`` (what each image drew)::

    python scripts/perturbation_examples.py --task drawer-open --output outputs/perturb-examples
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="drawer-open", help="a task of clipft's table")
    parser.add_argument("--output", default="outputs/perturb-examples", help="folder for the images")
    parser.add_argument("--trial", type=int, default=0, help="the evaluation trial whose scene is shown")
    parser.add_argument("--seed", type=int, default=0, help="the suite's seed (clipft eval --seed)")
    parser.add_argument("--camera", default="corner4")
    parser.add_argument("--image-size", type=int, default=224)
    args = parser.parse_args()

    import numpy as np
    from PIL import Image

    from clipft.eval.protocol import trial_perturbation_seeds, trial_variation
    from clipft.sim.perturb import KINDS, LEVELS, PerturbationConfig
    from clipft.sim.scenes import make_scene
    from clipft.tasks import resolve_tasks

    (task,) = resolve_tasks(args.task)
    output = Path(args.output)
    output.mkdir(parents=True, exist_ok=True)
    (seed,) = trial_perturbation_seeds(args.seed, task, [args.trial])
    rows, summary = [], {}
    for kind in KINDS:
        row = []
        for level in LEVELS:
            scene = make_scene(
                task,
                camera=args.camera,
                image_size=args.image_size,
                perturbation=PerturbationConfig(**{kind: level}),
            )
            try:
                scene.reset(trial_variation(args.seed, args.trial, task))
                drawn = scene.perturb(seed)
                image = scene.render()
            finally:
                scene.close()
            Image.fromarray(image).save(output / f"{kind}-{level}.png")
            summary[f"{kind}-{level}"] = drawn.summary() if drawn is not None else None
            row.append(image)
        rows.append(np.concatenate(row, axis=1))
    Image.fromarray(np.concatenate(rows, axis=0)).save(output / "grid.png")
    (output / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    print(f"{len(KINDS) * len(LEVELS)} images of {task.name} trial {args.trial} in {output} (grid.png: a row per kind)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

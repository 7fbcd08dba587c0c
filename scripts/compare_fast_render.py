"""Does a model read the fast path's images as it reads the 224-px path's? (issue 20)

Two lockstep worlds of the same variations take the same random commands, one rendering the
whole camera image (cropped and resized for the model: the reference), one the model's view
directly with simplified meshes (``EvalConfig.fast_render``), and a third the view with MetaWorld's
meshes (what the simplification adds). For every frame: the cosine of the
two image features; for every move: R1 - R2 on both paths, their sign agreement and correlation::

    OMP_NUM_THREADS=1 python scripts/compare_fast_render.py --model local-dir:EXPORT --steps 30
"""

from __future__ import annotations

import argparse
import json

import numpy as np


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", required=True, help="open_clip architecture or local-dir:EXPORT")
    parser.add_argument("--architecture", default="clipft-tiny-p16-112")
    parser.add_argument("--task", default="drawer-open")
    parser.add_argument("--trials", type=int, default=10)
    parser.add_argument("--steps", type=int, default=30, help="moves per trial (frames: trials x (steps + 1))")
    parser.add_argument("--command", type=float, default=0.5, help="random commands in +-this")
    parser.add_argument("--seed", type=int, default=7, help="MT1 seed of the variations")
    parser.add_argument("--json", default=None)
    args = parser.parse_args()

    import torch

    torch.set_num_threads(1)
    from clipft.control.clip_scorer import ClipScorer
    from clipft.control.sim_world import SimWorld, fast_render_options
    from clipft.models import ModelConfig
    from clipft.scoring import similarity_difference
    from clipft.sim.metaworld_scene import Variation
    from clipft.tasks import resolve_tasks

    task = resolve_tasks(args.task)[0]
    pretrained = args.model if args.model.startswith("local-dir:") else ""
    config = ModelConfig(architecture=args.architecture, pretrained=pretrained)
    scorer = ClipScorer(config, task.t1, task.t2)
    options = fast_render_options(True, scorer, 224)
    paths = {"reference": {}, "view_full_meshes": {"view": options["view"]}, "fast": options}
    worlds = [SimWorld(task, args.trials, steps=args.steps + 5, substeps=8, **extra) for extra in paths.values()]
    variations = [Variation(args.seed, index) for index in range(args.trials)]
    observations = [world.reset(variations) for world in worlds]
    features = [[scorer.encode_observation(observation)] for observation in observations]
    rng = np.random.default_rng(0)
    for _ in range(args.steps):
        commands = rng.uniform(-args.command, args.command, (args.trials, 3))
        for world, history in zip(worlds, features, strict=True):
            world.act(commands)
            history.append(scorer.encode_observation(world.observe()))
    for world in worlds:
        world.close()
    stacked = [torch.stack(history) for history in features]  # (steps + 1, K, D) per path
    signals = [
        np.stack(
            [similarity_difference(h[t], h[t - 1], scorer.text_features).numpy() for t in range(1, len(h))]
        ).ravel()
        for h in stacked
    ]
    reference = signals[0]
    large = np.abs(reference) >= np.median(np.abs(reference))
    figures = {
        "model": args.model,
        "frames": int(stacked[0].shape[0] * stacked[0].shape[1]),
        "moves": int(reference.size),
        "fast_render": {"view": str(options.get("view")), "mesh_cell_m": options.get("mesh_cell", 0.0)},
        "signal_median_abs_reference": float(np.median(np.abs(reference))),
    }
    for name, history, signal in zip(list(paths)[1:], stacked[1:], signals[1:], strict=True):
        cosine = torch.nn.functional.cosine_similarity(stacked[0], history, dim=-1).flatten().numpy()
        figures[name] = {
            "feature_cosine_median": float(np.median(cosine)),
            "feature_cosine_p5": float(np.percentile(cosine, 5)),
            "feature_cosine_min": float(cosine.min()),
            "signal_sign_agreement": float(np.mean(np.sign(reference) == np.sign(signal))),
            "signal_sign_agreement_larger_half": float(np.mean((np.sign(reference) == np.sign(signal))[large])),
            "signal_correlation": float(np.corrcoef(reference, signal)[0, 1]),
            "signal_median_abs_difference": float(np.median(np.abs(reference - signal))),
        }
    print(json.dumps(figures, indent=2))
    if args.json:
        with open(args.json, "w") as file:
            json.dump(figures, file, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

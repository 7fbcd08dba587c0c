"""Where one closed-loop control step of a CLIP scorer spends its time (the profile of issue 20).

Runs K lockstep trials of the paper's controller with one model and times each stage of every
control step by hand (perf_counter around the calls ``run_trials`` makes): the 8 held MetaWorld
substeps, MuJoCo's scene update, the GL context switch, ``mjr_render``, the pixel read-back, the
flips and copies, the crop/resize, the CLIP forward and the rest (controller, bookkeeping).
Then a cProfile of the same loop for the Python side. Run it on one core::

    OMP_NUM_THREADS=1 python scripts/profile_closed_loop.py --model local-dir:EXPORT [--model-view] [--crop 56,28,224,196]
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import time
from collections import defaultdict

import numpy as np


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", required=True, help="open_clip architecture or local-dir:EXPORT")
    parser.add_argument("--task", default="drawer-open")
    parser.add_argument("--trials", type=int, default=10)
    parser.add_argument("--steps", type=int, default=100)
    parser.add_argument("--image-size", type=int, default=224, help="camera image side")
    parser.add_argument(
        "--model-view", action="store_true", help="the fast path: render the model's view (crop, input size) directly"
    )
    parser.add_argument("--crop", default="", help="the model's crop of the camera image: left,top,right,bottom")
    parser.add_argument("--substeps", type=int, default=8)
    parser.add_argument("--cprofile", type=int, default=20, help="rows of the cProfile table (0: none)")
    args = parser.parse_args()

    import torch

    torch.set_num_threads(1)
    from clipft.control.clip_scorer import ClipScorer
    from clipft.control.controller import ControllerConfig, RandomizedController
    from clipft.control.sim_world import FAST_MESH_CELL, SimWorld, model_view
    from clipft.models import ModelConfig
    from clipft.preprocess import normalise_images, preprocess_images
    from clipft.scoring import similarity_difference
    from clipft.sim.frustum import narrow_frustum
    from clipft.sim.metaworld_scene import Variation
    from clipft.tasks import resolve_tasks

    task = resolve_tasks(args.task)[0]
    scorer = ClipScorer(
        ModelConfig(architecture=args.model, image_crop=[int(v) for v in args.crop.split(",") if v]), task.t1, task.t2
    )
    view = model_view(scorer, args.image_size) if args.model_view else None
    world = SimWorld(
        task,
        args.trials,
        image_size=args.image_size,
        steps=args.steps + 10,
        substeps=args.substeps,
        view=view,
        mesh_cell=FAST_MESH_CELL if view is not None else 0.0,  # as eval's fast path
    )
    variations = [Variation.for_episode(0, trial) for trial in range(args.trials)]
    times: dict[str, float] = defaultdict(float)

    def timed(name, function, *a, **k):
        start = time.perf_counter()
        result = function(*a, **k)
        times[name] += time.perf_counter() - start
        return result

    def render(scene) -> np.ndarray:
        scene.open_renderer()
        renderer = scene._renderer
        if scene._cull is not None:  # set up by the first frame (world.reset) of a view
            timed("frustum cull", scene._cull.apply, scene.env.data)
        timed("scene update (mjv_updateScene)", renderer.update_scene, scene.env.data, camera=scene.camera)
        if scene._box is not None:
            timed("scene update (mjv_updateScene)", narrow_frustum, renderer.scene, scene._box)
        timed("GL context switch", renderer._gl_context.make_current)
        timed("mjr_render", scene._mujoco.mjr_render, renderer._rect, renderer._scene, renderer._mjr_context)
        out = np.empty((renderer.height, renderer.width, 3), np.uint8)
        timed(
            "read-back (mjr_readPixels)", scene._mujoco.mjr_readPixels, out, None, renderer._rect, renderer._mjr_context
        )
        start = time.perf_counter()
        out = np.ascontiguousarray(np.flipud(out)[::-1, ::-1] if scene._flip else np.flipud(out))
        times["flips and copies"] += time.perf_counter() - start
        return out

    lockstep = None

    def observe_lockstep() -> np.ndarray:
        """The fast path: the K scenes drawn in one GL context and read back once (LockstepRenderer:
        each scene's fixed part kept, its moving geoms drawn over it), timed as one stage."""
        nonlocal lockstep
        from clipft.sim.lockstep_render import LockstepRenderer

        if lockstep is None:
            lockstep = LockstepRenderer(world.scenes, view.size)
        images = np.empty((len(world.scenes), view.size, view.size, 3), np.uint8)
        return timed("render (LockstepRenderer.render)", lockstep.render, range(len(world.scenes)), images)

    def observe_images() -> np.ndarray:
        if view is not None:
            return observe_lockstep()
        images = [render(scene) for scene in world.scenes]
        return timed("flips and copies", np.stack, images)

    observation = world.reset(variations)
    world.render = False  # the images are rendered (and timed) here, stage by stage
    controller = RandomizedController(ControllerConfig(), world.trials, np.random.default_rng(0))
    controller.reset(observation.robot, observation.object)
    before = (
        scorer.encode(observe_images())
        if view is None
        else scorer.encode_pixels(preprocess_images(observe_images(), scorer.image_size, []))
    )
    total_start = time.perf_counter()
    for _ in range(args.steps):
        images = observe_images()
        if view is None:
            pixels = timed("crop/resize (bicubic)", preprocess_images, images, scorer.image_size, scorer.crop)
        else:
            pixels = timed("crop/resize (bicubic)", preprocess_images, images, scorer.image_size, [])
        batch = timed("normalise", normalise_images, pixels, scorer.mean, scorer.std)
        with torch.no_grad():
            now = timed("CLIP forward", scorer.model.encode_image, batch).float()
        signal = timed("R1 - R2", similarity_difference, now, before, scorer.text_features).numpy()
        before = now
        command = timed("controller", controller.step, signal.astype(np.float64), observation.robot, observation.object)
        for number, (scene, row) in enumerate(zip(world.scenes, command, strict=True)):
            start = time.perf_counter()
            world._observations[number], info = scene.step(scene.controller_action(row), world.substeps)
            times[f"physics ({args.substeps} MetaWorld substeps)"] += time.perf_counter() - start
        observation = timed("observation bookkeeping", world.observe)
    total = time.perf_counter() - total_start
    control_steps = args.steps * args.trials
    print(
        f"{args.task}, model {args.model} ({scorer.image_size} px input), camera {args.image_size} px, "
        f"{args.trials} trials in lockstep, {args.steps} steps: {control_steps / total:.1f} control steps/s"
    )
    print(f"{'stage':40s} {'ms / control step':>18s} {'share':>7s}")
    accounted = 0.0
    for name, seconds in sorted(times.items(), key=lambda item: -item[1]):
        accounted += seconds
        print(f"{name:40s} {1000 * seconds / control_steps:18.3f} {seconds / total:7.1%}")
    rest = total - accounted
    print(f"{'rest (loop, Python)':40s} {1000 * rest / control_steps:18.3f} {rest / total:7.1%}")
    if args.cprofile:
        from clipft.control.closed_loop import run_trials

        world.render = True
        profile = cProfile.Profile()
        profile.enable()
        run_trials(
            world,
            scorer,
            variations,
            args.steps // 2,
            task.success_distance,
            ControllerConfig(),
            np.random.default_rng(0),
        )
        profile.disable()
        pstats.Stats(profile).sort_stats("tottime").print_stats(args.cprofile)
    world.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Can an image model see where a task's object must go? The goal and the object in a fixed camera's view.

An image model steers only toward what the camera shows. For each task and variation this projects the
goal (``_target_pos``, measured from ``success_offset``) and the object (obs[4:7]) into the camera image
(clipft's orientation: the corner cameras flipped), and reads MuJoCo's depth image there: a point is in
view when it falls inside the crop, and unoccluded when nothing nearer than it (by more than ``--margin``)
covers its pixel (at the start of the episode; the object's point is its centre, so ``--object-margin``). It also writes one image
per task, the first variations' start frames with the goal marked, to look at::

    OMP_NUM_THREADS=1 python scripts/goal_visibility.py --tasks push,soccer --crop 56,28,224,196 --out DIR

What marks a goal that is in view (a fixture, a net, a hole, a marker) is the task's, and docs/results.md
says it per task.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def project(model, data, camera_id: int, point: np.ndarray, size: int, flipped: bool) -> tuple[float, float, float]:
    """(column, row, depth in m) of a world point in the camera's ``size`` x ``size`` image."""
    position, rotation = data.cam_xpos[camera_id], data.cam_xmat[camera_id].reshape(3, 3)
    local = rotation.T @ (point - position)  # MuJoCo's camera looks along -z, y up
    depth = -local[2]
    focal = 0.5 * size / np.tan(np.deg2rad(model.cam_fovy[camera_id]) / 2)
    column, row = size / 2 + focal * local[0] / depth, size / 2 - focal * local[1] / depth
    if flipped:
        column, row = size - column, size - row
    return float(column), float(row), float(depth)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", required=True, help="comma list of clipft task names")
    parser.add_argument("--camera", default="corner4")
    parser.add_argument("--size", type=int, default=224)
    parser.add_argument("--crop", default="", help="x0,y0,x1,y1 of the model's crop (empty: the whole image)")
    parser.add_argument("--variations", type=int, default=20, help="variations of MT1 seed --seed")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--margin", type=float, default=0.01, help="m nearer than the goal that counts as covering it")
    parser.add_argument(
        "--object-margin", type=float, default=0.05, help="the same for the object's centre (more than its half size)"
    )
    parser.add_argument("--out", default="outputs/visibility")
    args = parser.parse_args()

    import mujoco
    from PIL import Image, ImageDraw

    from clipft.sim.metaworld_scene import FLIPPED_CAMERAS, MetaWorldScene, Variation
    from clipft.tasks import resolve_tasks

    crop = tuple(int(value) for value in args.crop.split(",")) if args.crop else (0, 0, args.size, args.size)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    flipped = args.camera in FLIPPED_CAMERAS
    summary = {}
    for task in resolve_tasks(args.tasks):
        scene = MetaWorldScene(task, camera=args.camera, image_size=args.size)
        model, data = scene.env.model, scene.env.data
        camera_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, args.camera)
        depth_renderer = mujoco.Renderer(model, args.size, args.size)
        depth_renderer.enable_depth_rendering()
        counts = {"goal_in_crop": 0, "goal_unoccluded": 0, "object_in_crop": 0, "object_unoccluded": 0}
        tiles = []
        for index in range(args.variations):
            observation = scene.reset(Variation(args.seed, index))
            depth_renderer.update_scene(data, camera=args.camera)
            depth = depth_renderer.render()
            if flipped:
                depth = depth[::-1, ::-1]
            goal = observation.target_position - np.asarray(task.success_offset)
            for name, point in (("goal", goal), ("object", observation.object_position)):
                column, row, distance = project(model, data, camera_id, point, args.size, flipped)
                inside = crop[0] <= column < crop[2] and crop[1] <= row < crop[3]
                counts[f"{name}_in_crop"] += inside
                if inside:
                    margin = args.margin if name == "goal" else args.object_margin
                    counts[f"{name}_unoccluded"] += bool(depth[int(row), int(column)] > distance - margin)
                if name == "goal" and index < 4:
                    image = Image.fromarray(scene.render())
                    draw = ImageDraw.Draw(image)
                    draw.line([(column - 6, row), (column + 6, row)], fill=(0, 255, 0), width=2)
                    draw.line([(column, row - 6), (column, row + 6)], fill=(0, 255, 0), width=2)
                    draw.rectangle(crop, outline=(255, 255, 0))
                    tiles.append(np.asarray(image))
        depth_renderer.close()
        scene.close()
        Image.fromarray(np.concatenate(tiles, axis=1)).save(out / f"{task.name}_{args.camera}.png")
        summary[task.name] = {key: value / args.variations for key, value in counts.items()}
        print(task.name, json.dumps(summary[task.name]))
    (out / f"visibility_{args.camera}.json").write_text(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

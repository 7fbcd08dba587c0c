"""K simulated trials in lockstep behind the controller's world interface.

The world observes robot (MetaWorld: end-effector) and object (handle) positions, and the
camera images when a scorer needs them (through the scene's ``render``, the same function the
collector used), and applies the controller's per-axis command through the scene's
``controller_action`` (MetaWorld: xyz action with the gripper held closed, +1: needed for
drawer-open; the paper leaves the gripper unspecified). The scenes are MetaWorld's or clipft's
rearrangement twins (``clipft.sim.scenes.make_scene``).

One control step is ``substeps`` MetaWorld steps with the command held: a MetaWorld step is
12.5 ms of simulated time (frame_skip 5 x 2.5 ms), so ``substeps=8`` gives the paper's 0.1 s
control step (section 4.2), and the controller's 10-step stuck window is then its "last 1.0 s".
The rearrangement scenes have their own control step (0.2 s, 1.0 s), integrated exactly;
there ``substeps`` changes nothing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from clipft.sim.metaworld_scene import FAST_MESH_CELL, ImageView, Variation
from clipft.sim.perturb import PerturbationConfig
from clipft.sim.scenes import make_scene, supports_view
from clipft.tasks import TaskSpec


@dataclass
class WorldObservation:
    robot: np.ndarray
    """(K, 3) robot coordinates along the controller's axes (end-effector positions; a wheeled
    base: distance driven along its heading, heading, 0)."""
    object: np.ndarray
    """(K, 3) handle positions."""
    target: np.ndarray
    """(K, 3) handle goal positions (only the Goal oracle may look)."""
    images: np.ndarray | None
    """(K, H, W, 3) uint8 camera images, when rendering."""
    success_distance: np.ndarray
    """(K,) handle-to-target distance along the handle's motion."""
    metaworld_success: np.ndarray
    """(K,) MetaWorld's own info['success']."""
    image_view: ImageView | None = None
    """What ``images`` show: None, the whole camera images; else a model's view of them (its crop,
    rendered at its input size), which that model takes as they are."""
    active: np.ndarray | None = None
    """(K,) the trials still running, when some were retired (``SimWorld.retire``): a retired
    trial's scene is no longer stepped or rendered, its entries repeat its last observation."""


def model_view(scorer, camera_size: int) -> ImageView | None:
    """The view of a ``camera_size`` camera image that an image scorer's model sees (its crop
    and input size), or None where it sees the whole image at the camera's size (nothing to save)
    or the scorer takes no images."""
    if not getattr(scorer, "needs_images", False) or not hasattr(scorer, "image_size"):
        return None
    crop = tuple(getattr(scorer, "crop", None) or ())
    if not crop and scorer.image_size == camera_size:
        return None
    return ImageView(camera_size=camera_size, crop=crop, size=scorer.image_size)


def fast_render_options(fast: bool, scorer, camera_size: int, perturbation: PerturbationConfig | None = None) -> dict:
    """``SimWorld`` options of the fast path for a scorer (``EvalConfig.fast_render``): its model's
    view with simplified meshes; none when ``fast`` is off, the model sees the whole camera image, or
    ``perturbation`` corrupts the images (noise, blur and JPEG act on the whole camera image, as a
    real camera's: such a column takes the reference path)."""
    if perturbation is not None and perturbation.corrupts_images:
        return {}
    view = model_view(scorer, camera_size) if fast else None
    return {} if view is None else {"view": view, "mesh_cell": FAST_MESH_CELL}


class SimWorld:
    """K scenes of one task; ``reset(variations)`` then ``observe()`` / ``act(commands)``."""

    def __init__(
        self,
        task: TaskSpec,
        trials: int,
        camera: str = "corner4",
        image_size: int = 224,
        render: bool = True,
        steps: int | None = None,
        substeps: int = 1,
        view: ImageView | None = None,
        mesh_cell: float = 0.0,
        perturbation: PerturbationConfig | None = None,
        perturbation_seeds: list | None = None,
    ):
        """``steps``: control steps per episode (default the task's); ``substeps``: MetaWorld steps
        per control step, the command held over them (8: the paper's 0.1 s control step).

        ``view`` (the fast path, ``model_view(scorer, image_size)``): render only what the scorer's
        model sees, its crop of the ``image_size`` camera image straight at its input size; the
        observations say so (``image_view``). ``mesh_cell`` > 0 (the fast path: ``FAST_MESH_CELL``):
        render simplified meshes (``simplified_meshes``). Tasks whose scenes cannot
        (``supports_view``) render the whole camera image with MetaWorld's meshes, as without them.

        ``perturbation`` with one seed sequence per trial (``perturbation_seeds``): each reset draws
        trial k's perturbation from seed k (``clipft.sim.perturb``), so a trial looks the same whatever
        its batch or column. A view renders the perturbed scene exactly as the whole image does (the
        lockstep renderer keeps each trial's fixed part with its perturbation); image corruptions need
        the whole camera image and refuse a view (``fast_render_options`` leaves it out)."""
        if substeps < 1:
            raise ValueError(f"substeps must be >= 1, got {substeps}")
        self.perturbation = perturbation if perturbation is not None and perturbation.active else None
        if self.perturbation is not None and len(perturbation_seeds or ()) != trials:
            raise ValueError(f"a perturbed world needs one perturbation seed per trial ({trials})")
        self.perturbation_seeds = list(perturbation_seeds or ()) if self.perturbation is not None else []
        self.task = task
        self.render = render
        self.substeps = substeps
        fast = supports_view(task)
        self.view = view if fast else None
        self.mesh_cell = mesh_cell if fast else 0.0
        self._image_side = self.view.size if self.view is not None else image_size
        self.scenes = [
            make_scene(
                task,
                camera=camera,
                image_size=image_size,
                max_steps=(steps or task.episode_steps) * substeps,
                view=self.view,
                mesh_cell=self.mesh_cell,
                perturbation=self.perturbation,
            )
            for _ in range(trials)
        ]
        self._observations = [None] * trials
        self._success = np.zeros(trials, dtype=bool)
        self._images: np.ndarray | None = None
        self._last_images: np.ndarray | None = None
        self._retired = np.zeros(trials, dtype=bool)
        self._lockstep = None  # the fast path's renderer of all K scenes (LockstepRenderer), on the first frame

    @property
    def trials(self) -> int:
        return len(self.scenes)

    def reset(self, variations: list[Variation]) -> WorldObservation:
        for number, (scene, variation) in enumerate(zip(self.scenes, variations, strict=True)):
            self._observations[number] = scene.reset(variation)
            if self.perturbation is not None:
                scene.perturb(self.perturbation_seeds[number])
        self._success[:] = False
        self._retired[:] = False
        self._images = self._last_images = None
        return self.observe()

    def perturbations(self) -> list[dict | None]:
        """What each trial's perturbation drew (``TrialPerturbation.summary``), for its record; None
        for a trial of an unperturbed world."""
        return [scene.appearance.summary() if scene.appearance is not None else None for scene in self.scenes]

    def retire(self, rows: np.ndarray) -> None:
        """Stop stepping and rendering the trials of ``rows`` ((K,) bool) until the next reset: a
        trial that has succeeded (``stop_at_success``) costs nothing more."""
        self._retired |= np.asarray(rows, dtype=bool)

    def observe(self) -> WorldObservation:
        observations = self._observations
        return WorldObservation(
            robot=np.stack(
                [
                    observation.robot_position if observation.control_position is None else observation.control_position
                    for observation in observations
                ]
            ),
            object=np.stack([observation.object_position for observation in observations]),
            target=np.stack([observation.target_position for observation in observations]),
            images=self._render_all() if self.render else None,
            success_distance=np.array(
                [
                    scene.success_distance(observation)
                    for scene, observation in zip(self.scenes, observations, strict=True)
                ]
            ),
            metaworld_success=self._success.copy(),
            image_view=self.view if self.render else None,
            active=~self._retired if self._retired.any() else None,
        )

    def _render_all(self) -> np.ndarray:
        """The K camera images: retired trials keep their last image, the others are rendered."""
        keep = self._retired if self._last_images is not None else np.zeros(self.trials, dtype=bool)
        if self.view is None and not keep.any():
            images = np.stack([scene.render() for scene in self.scenes])
        else:
            if keep.any():
                images = self._last_images.copy()
            else:
                images = np.empty((len(self.scenes), self._image_side, self._image_side, 3), dtype=np.uint8)
            if self.view is None:
                for row in np.flatnonzero(~keep):
                    images[row] = self.scenes[row].render()
            else:  # a model's view: the K scenes in one GL context, read back at once
                if self._lockstep is None:
                    from clipft.sim.lockstep_render import LockstepRenderer

                    self._lockstep = LockstepRenderer(self.scenes, self.view.size)
                self._lockstep.render(np.flatnonzero(~keep), images)
        self._images = self._last_images = images
        return images

    def snapshot(self, row: int) -> np.ndarray:
        """The current camera image of one trial (the scored image when the world renders)."""
        if self.render and self._images is not None:
            return self._images[row]
        return self.scenes[row].render()

    def act(self, commands: np.ndarray) -> None:
        self._images = None
        for number, (scene, command) in enumerate(zip(self.scenes, commands, strict=True)):
            if self._retired[number]:
                continue
            self._observations[number], info = scene.step(scene.controller_action(command), self.substeps)
            self._success[number] = bool(info.get("success", False))

    def close(self) -> None:
        if self._lockstep is not None:
            self._lockstep.close()
            self._lockstep = None
        for scene in self.scenes:
            scene.close()

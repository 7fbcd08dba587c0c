"""One constructor for every simulated scene, MetaWorld's or clipft's own (by the task's ``simulator``)."""

from __future__ import annotations

from clipft.tasks import TaskSpec


def make_scene(
    task: TaskSpec,
    camera: str = "corner4",
    image_size: int = 224,
    max_steps: int | None = None,
    view=None,
    mesh_cell: float = 0.0,
    perturbation=None,
):
    """A scene with the shared interface: reset(variation), step(action, substeps), render(),
    success_distance(observation), controller_action(command), open_renderer(), close(), and
    perturb(seed) after each reset when it has a ``perturbation`` (a ``PerturbationConfig``).

    ``view`` (an ``ImageView``) and ``mesh_cell``: render only a model's view of the camera image,
    with simplified meshes (MetaWorld scenes; see ``supports_view``)."""
    if task.simulator == "rearrange":
        if view is not None or mesh_cell:
            raise ValueError(f"task {task.name!r}: the rearrangement scenes render the whole camera image only")
        from clipft.sim.rearrange import RearrangeScene

        return RearrangeScene(
            task, camera=camera, image_size=image_size, max_steps=max_steps, perturbation=perturbation
        )
    if task.simulator != "metaworld":
        raise ValueError(f"task {task.name!r}: unknown simulator {task.simulator!r} (metaworld, rearrange)")
    from clipft.sim.metaworld_scene import MetaWorldScene

    return MetaWorldScene(
        task,
        camera=camera,
        image_size=image_size,
        max_steps=max_steps,
        view=view,
        mesh_cell=mesh_cell,
        perturbation=perturbation,
    )


def supports_view(task: TaskSpec) -> bool:
    """Whether the task's scenes can render a model's view directly (``make_scene(view=...)``)."""
    return task.simulator == "metaworld"

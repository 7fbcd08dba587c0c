"""The fast path: scenes render a model's view (its crop, at its input size) straight away."""

import numpy as np
import pytest
import torch
from conftest import lockstep_pair
from PIL import Image

from clipft.preprocess import crop_and_resize
from clipft.sim.metaworld_scene import ImageView, Variation
from clipft.tasks import PAPER_TASKS


def test_a_view_must_lie_inside_its_camera_image():
    with pytest.raises(ValueError, match="not inside"):
        ImageView(camera_size=224, crop=(100, 0, 240, 112), size=112)
    with pytest.raises(ValueError, match="not inside"):
        ImageView(camera_size=224, crop=(50, 10, 50, 100), size=112)
    view = ImageView(camera_size=224, crop=(0, 56, 112, 224), size=112)
    assert view.box(flipped=False) == (0.0, 0.25, 0.5, 1.0)
    assert view.box(flipped=True) == (0.5, 0.0, 1.0, 0.75)  # the stored image is MuJoCo's rotated 180 degrees
    assert ImageView(camera_size=224, crop=(), size=112).box(flipped=True) == (0.0, 0.0, 1.0, 1.0)


def test_model_view_of_a_scorer():
    from clipft.control.closed_loop import GoalScorer
    from clipft.control.sim_world import model_view

    class Scorer:
        needs_images = True
        image_size = 112
        crop = [10, 20, 200, 210]

    assert model_view(Scorer(), 224) == ImageView(224, (10, 20, 200, 210), 112)
    Scorer.crop = []
    assert model_view(Scorer(), 224) == ImageView(224, (), 112)
    assert model_view(Scorer(), 112) is None  # the whole camera image at the model's size: nothing to save
    assert model_view(GoalScorer(), 224) is None


def _scene(view=None, camera="corner4", image_size=224, mesh_cell=0.0):
    from clipft.sim.metaworld_scene import MetaWorldScene

    scene = MetaWorldScene(
        PAPER_TASKS["drawer-open"], camera=camera, image_size=image_size, view=view, mesh_cell=mesh_cell
    )
    scene.reset(Variation(seed=3, index=7))
    rng = np.random.default_rng(1)
    for _ in range(5):  # move the arm off its start pose
        scene.step(scene.controller_action(rng.uniform(-1, 1, 3)), substeps=4)
    return scene


@pytest.mark.metaworld
@pytest.mark.parametrize("camera", ["corner4", "topview"])  # a flipped camera and an upright one
def test_a_crop_rendered_at_its_own_size_is_the_crop_of_the_camera_image(camera):
    crop = (30, 50, 142, 162)
    full, cropped = _scene(camera=camera), _scene(ImageView(224, crop, 112), camera=camera)
    try:
        reference = full.render()[crop[1] : crop[3], crop[0] : crop[2]]
        image = cropped.render()
        assert image.shape == (112, 112, 3)
        np.testing.assert_array_equal(image, reference)
        out = np.zeros_like(image)
        assert cropped.render(out=out) is out
        np.testing.assert_array_equal(out, reference)
    finally:
        full.close()
        cropped.close()


@pytest.mark.metaworld
@pytest.mark.parametrize("crop", [(56, 28, 224, 196), (60, 60, 170, 170)])
def test_geoms_outside_the_view_are_left_out_and_the_image_stays_the_same(crop):
    """The six-task recipe's crop leaves the Sawyer's base and shoulder outside; (60, 60, 170, 170)
    crops all four sides (the frustum is the average of MuJoCo's two eye cameras)."""
    from clipft.sim.frustum import HIDDEN_GEOM_GROUP, narrow_frustum

    culled, plain = _scene(ImageView(224, crop, 112)), _scene(ImageView(224, crop, 112))
    rng = np.random.default_rng(2)
    try:
        for _ in range(4):
            action = culled.controller_action(rng.uniform(-1, 1, 3))
            culled.step(action, substeps=8)
            plain.step(action, substeps=8)
            image = culled.render()
            plain.open_renderer()  # the same scene drawn with every geom
            plain._renderer.update_scene(plain.env.data, camera=plain.camera)
            narrow_frustum(plain._renderer.scene, plain._box)
            np.testing.assert_array_equal(image, plain._renderer.render()[::-1, ::-1])
            hidden = culled._cull.outside(culled.env.data)
            assert len(hidden) >= 5 and (culled._renderer.model.geom_group[hidden] == HIDDEN_GEOM_GROUP).all()
        assert culled._renderer.scene.ngeom < plain._renderer.scene.ngeom
        assert (culled.env.model.geom_group[hidden] < HIDDEN_GEOM_GROUP).all()  # the simulation's model is untouched
    finally:
        culled.close()
        plain.close()


@pytest.mark.metaworld
def test_the_cull_takes_the_frustum_mujoco_draws_a_mono_image_from():
    """An ``mjvScene`` holds two eye cameras the camera's ``ipd`` (6.8 cm) apart and ``mjr_render``
    draws a mono image from their average: a cull from one eye left out the door's geoms at the
    view's edge on this trajectory (3 pixels at step 10)."""
    from clipft.control.sim_world import FAST_MESH_CELL, SimWorld

    task, view = PAPER_TASKS["door-close"], ImageView(224, (56, 28, 224, 196), 112)
    culled, plain = (SimWorld(task, 1, steps=20, substeps=8, view=view, mesh_cell=FAST_MESH_CELL) for _ in range(2))
    plain.scenes[0]._fixed_camera = False  # no cull: every geom drawn
    rng = np.random.default_rng(0)
    try:
        first, second = culled.reset([Variation(0, 0)]), plain.reset([Variation(0, 0)])
        for _ in range(12):
            np.testing.assert_array_equal(first.images, second.images)
            command = rng.uniform(-1, 1, (10, 3))[:1]  # trial 0 of a lockstep batch of 10
            culled.act(command)
            plain.act(command)
            first, second = culled.observe(), plain.observe()
    finally:
        culled.close()
        plain.close()


@pytest.mark.metaworld
@pytest.mark.parametrize("crop", [(), (20, 40, 200, 220)])
def test_the_rendered_view_matches_the_camera_image_cropped_and_resized(crop):
    """Rendered at 112 px, the view is the 224-px image's bicubic resize up to aliasing: a few
    grey levels on average, the same picture."""
    full, direct = _scene(), _scene(ImageView(224, crop, 112))
    try:
        reference = np.asarray(crop_and_resize(Image.fromarray(full.render()), list(crop), 112)).astype(float)
        image = direct.render().astype(float)
        assert image.shape == reference.shape == (112, 112, 3)
        assert np.abs(image - reference).mean() < 5.0
        assert np.corrcoef(image.ravel(), reference.ravel())[0, 1] > 0.97
        shifted = np.roll(reference, 4, axis=1)  # a 4-px shift of the same picture is further away
        assert np.abs(image - reference).mean() < 0.6 * np.abs(image - shifted).mean()
    finally:
        full.close()
        direct.close()


@pytest.mark.metaworld
def test_a_world_with_a_model_view_feeds_the_scorer_its_inputs_directly():
    from clipft.control.clip_scorer import ClipScorer
    from clipft.control.closed_loop import run_trials
    from clipft.control.controller import ControllerConfig
    from clipft.control.sim_world import SimWorld, model_view
    from clipft.models import ModelConfig

    task = PAPER_TASKS["drawer-open"]
    torch.manual_seed(0)
    scorer = ClipScorer(ModelConfig(architecture="clipft-tiny-p16-112"), task.t1, task.t2)
    view = model_view(scorer, 224)
    reference, fast = SimWorld(task, 2, steps=5), SimWorld(task, 2, steps=5, view=view)
    try:
        variations = [Variation(0, 0), Variation(0, 1)]
        slow, quick = reference.reset(variations), fast.reset(variations)
        assert slow.image_view is None and slow.images.shape == (2, 224, 224, 3)
        assert quick.image_view == view and quick.images.shape == (2, 112, 112, 3)
        pixels = torch.from_numpy(quick.images.transpose(0, 3, 1, 2).copy())
        torch.testing.assert_close(scorer.encode_observation(quick), scorer.encode_pixels(pixels))
        cosine = torch.nn.functional.cosine_similarity(
            scorer.encode_observation(slow), scorer.encode_observation(quick)
        )
        assert (cosine > 0.9).all()
        with pytest.raises(ValueError, match="not this model's"):
            other = ClipScorer(ModelConfig(architecture="clipft-tiny-p16-160"), task.t1, task.t2)
            other.encode_observation(quick)
        records = run_trials(
            fast, scorer, variations, 5, task.success_distance, ControllerConfig(), np.random.default_rng(0)
        )
        assert records.distance.shape == (2, 6)
    finally:
        reference.close()
        fast.close()


@pytest.mark.metaworld
def test_tasks_without_view_rendering_fall_back_to_the_camera_image():
    from clipft.control.sim_world import SimWorld
    from clipft.sim.scenes import make_scene, supports_view
    from clipft.tasks import TASKS

    task = TASKS["box-rearrangement"]
    assert not supports_view(task) and supports_view(PAPER_TASKS["drawer-open"])
    with pytest.raises(ValueError, match="whole camera image"):
        make_scene(task, view=ImageView(224, (), 112))
    world = SimWorld(task, 1, steps=2, view=ImageView(224, (), 112))
    try:
        observation = world.reset([Variation(0, 0)])
        assert world.view is None and observation.image_view is None
        assert observation.images.shape == (1, 224, 224, 3)
    finally:
        world.close()


@pytest.mark.metaworld
def test_simplified_meshes_keep_the_picture_with_fewer_faces():
    from clipft.sim.metaworld_scene import simplified_meshes

    full, simple = _scene(ImageView(224, (), 112)), _scene(ImageView(224, (), 112), mesh_cell=0.004)
    try:
        model = simple.env.model
        faces = model.mesh_facenum.copy()
        reduced = simplified_meshes(model, 0.004)
        assert reduced.mesh_face.shape == model.mesh_face.shape
        assert reduced.mesh_facenum.sum() < 0.6 * faces.sum()
        assert (reduced.mesh_facenum <= faces).all() and (reduced.mesh_facenum > 0).all()
        np.testing.assert_array_equal(model.mesh_facenum, faces)  # the simulated model is untouched
        image, reference = simple.render().astype(float), full.render().astype(float)
        assert np.abs(image - reference).mean() < 2.0
        assert np.corrcoef(image.ravel(), reference.ravel())[0, 1] > 0.98
    finally:
        full.close()
        simple.close()


def test_fast_render_options_follow_the_switch_and_the_model():
    from clipft.control.closed_loop import GoalScorer
    from clipft.control.sim_world import FAST_MESH_CELL, fast_render_options

    class Scorer:
        needs_images = True
        image_size = 112
        crop = []

    assert fast_render_options(False, Scorer(), 224) == {}
    assert fast_render_options(True, Scorer(), 224) == {"view": ImageView(224, (), 112), "mesh_cell": FAST_MESH_CELL}
    assert fast_render_options(True, Scorer(), 112) == {}
    assert fast_render_options(True, GoalScorer(), 224) == {}


@pytest.mark.metaworld
@pytest.mark.parametrize("max_width", [8192, 250])  # all scenes in one row, and two to a row
def test_one_context_draws_the_lockstep_scenes_as_each_scene_renders_itself(monkeypatch, max_width):
    import clipft.sim.lockstep_render as lockstep

    monkeypatch.setattr(lockstep, "MAX_WIDTH", max_width)
    view = ImageView(224, (56, 28, 224, 196), 112)
    own = [_scene(view, camera=camera, mesh_cell=0.004) for camera in ("corner4", "topview", "corner4")]
    drawn = [_scene(view, camera=camera, mesh_cell=0.004) for camera in ("corner4", "topview", "corner4")]
    drawn[2].step(drawn[2].controller_action(np.array([1.0, 0.0, 0.0])), substeps=4)
    own[2].step(own[2].controller_action(np.array([1.0, 0.0, 0.0])), substeps=4)
    renderer = lockstep.LockstepRenderer(drawn, 112)
    try:
        assert (renderer.per_row, renderer.rows) == ((3, 1) if max_width == 8192 else (2, 2))
        images = np.zeros((3, 112, 112, 3), dtype=np.uint8)
        renderer.render([0, 2], images)  # a retired row (1) is left as it was
        assert not images[1].any()
        renderer.render([1], images)
        for scene, image in zip(own, images, strict=True):
            differing = (image != scene.render()).any(axis=2).sum()
            assert differing <= 20  # of 12,544: llvmpipe rounds a few edge pixels differently off the origin
        assert drawn[0]._renderer is None  # the scenes opened no GL context of their own
    finally:
        renderer.close()
        for scene in own + drawn:
            scene.close()


@pytest.mark.metaworld
@pytest.mark.parametrize("task", ["drawer-open", "door-close", "window-open"])
def test_the_fixed_part_drawn_once_gives_the_image_of_the_whole_scene(task):
    """Each frame draws only the moving geoms over each scene's kept fixed part: bit for bit the
    image of the whole scene, through a reset that moves the fixtures. A window's glass blends with
    what lies behind it, so its scenes are drawn whole."""
    worlds, (parts, whole) = lockstep_pair(task, 3)
    rng = np.random.default_rng(0)
    images = [np.zeros((3, 112, 112, 3), dtype=np.uint8) for _ in range(2)]
    try:
        for step in range(12):
            if step == 6:  # new variations: the fixtures move, the fixed parts are drawn again
                kept = list(parts._background_poses)
                for scenes in worlds:
                    for trial, scene in enumerate(scenes):
                        scene.reset(Variation.for_episode(0, trial + 3))
            parts.render(range(3), images[0])
            whole.render(range(3), images[1])
            whole._composite[:] = False  # decided on the first frame: from now on, whole scenes
            assert np.array_equal(images[0], images[1])
            for scene_a, scene_b in zip(*worlds, strict=True):
                action = scene_a.controller_action(rng.uniform(-1, 1, 3))
                scene_a.step(action, substeps=4)
                scene_b.step(action, substeps=4)
        assert parts._composite.all() == (task != "window-open")
        if task != "window-open":
            assert worlds[0][0].fixed_geoms.sum() >= 5
            assert not any(np.array_equal(a, b) for a, b in zip(kept, parts._background_poses, strict=True))
        else:
            assert all(poses is None for poses in parts._background_poses)
    finally:
        for renderer in (parts, whole):
            renderer.close()
        for scene in worlds[0] + worlds[1]:
            scene.close()


@pytest.mark.metaworld
def test_only_a_fixed_cameras_view_draws_its_parts():
    scene = _scene()  # the whole camera image: no view
    try:
        with pytest.raises(ValueError, match="only a view of a fixed camera"):
            scene.updated_scene("moving")
        with pytest.raises(ValueError, match="unknown scene part 'static'; parts: all, fixed, moving"):
            scene.updated_scene("static")
    finally:
        scene.close()

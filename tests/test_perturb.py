"""Perturbations of the images (clipft.sim.perturb): off is today's images bit for bit, each kind changes
what it should, a trial draws the same perturbation in every column, batch and worker, bad levels are one line."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from conftest import Progress, lockstep_pair

from clipft.errors import ConfigError
from clipft.sim.metaworld_scene import ImageView, Variation
from clipft.sim.perturb import (
    BLUR_LEVELS,
    CAMERA_LEVELS,
    COLOUR_LEVELS,
    DISTRACTOR_LEVELS,
    JPEG_LEVELS,
    KINDS,
    LIGHT_LEVELS,
    NOISE_LEVELS,
    PerturbationConfig,
    TrialPerturbation,
)
from clipft.tasks import PAPER_TASKS, REARRANGE_TASKS

LEVELS = ("low", "middle", "high")


def _photo(seed: int = 0, size: int = 96) -> np.ndarray:
    """A seeded image with edges and texture (blocks of colour plus fine noise)."""
    rng = np.random.default_rng(seed)
    blocks = rng.integers(0, 256, (size // 8, size // 8, 3)).repeat(8, 0).repeat(8, 1)
    return np.clip(blocks + rng.normal(0, 12, blocks.shape), 0, 255).astype(np.uint8)


def _psnr(image: np.ndarray, reference: np.ndarray) -> float:
    error = np.mean((image.astype(np.float64) - reference) ** 2)
    return float(10 * np.log10(255**2 / error)) if error else float("inf")


def test_every_kind_is_off_by_default_and_a_bad_level_is_one_line():
    config = PerturbationConfig()
    assert not config.active and not config.corrupts_images and config.describe() == "none"
    with pytest.raises(ConfigError, match=r"^perturbation\.jpeg must be one of off, low, middle, high, got 'huge'$"):
        PerturbationConfig(jpeg="huge").validate()
    on = PerturbationConfig(camera="middle", jpeg="high")
    assert on.active and on.corrupts_images and on.describe() == "camera middle, jpeg high"
    assert on.flags() == " --perturbation.camera middle --perturbation.jpeg high"


def test_the_documented_levels_are_the_levels_used():
    """Each field's docstring (clipft eval --help, docs/reference.md) gives its levels' values."""
    import ast
    import inspect
    import textwrap

    body = ast.parse(textwrap.dedent(inspect.getsource(PerturbationConfig))).body[0].body
    docs = {
        statement.target.id: " ".join(following.value.value.split())
        for statement, following in zip(body, body[1:], strict=False)
        if isinstance(statement, ast.AnnAssign) and isinstance(following, ast.Expr)
    }

    def joined(values, unit: str = "") -> str:
        return " / ".join(f"{value:g}" for value in values) + unit

    expected = {
        "camera": [
            joined((v[0] * 100 for v in CAMERA_LEVELS.values()), " cm"),
            joined((v[1] for v in CAMERA_LEVELS.values()), " degrees"),
        ],
        "light": [
            joined(v[0] for v in LIGHT_LEVELS.values()),
            joined((v[1] for v in LIGHT_LEVELS.values()), " degrees"),
            joined(v[2] for v in LIGHT_LEVELS.values()),
        ],
        "colours": [joined(COLOUR_LEVELS.values())],
        "distractors": [", ".join(f"{count} of {size * 100:g} cm" for count, size in DISTRACTOR_LEVELS.values())],
        "noise": [joined(NOISE_LEVELS.values(), " grey levels")],
        "blur": [joined(BLUR_LEVELS.values(), " pixels")],
        "jpeg": [joined(JPEG_LEVELS.values())],
    }
    assert set(expected) == set(KINDS) == set(docs)
    for kind, values in expected.items():
        for value in values:
            assert value in docs[kind], (kind, value, docs[kind])


def test_image_corruptions_lower_fidelity_with_their_level():
    image = _photo()
    previous = {"jpeg": np.inf, "blur": np.inf}
    for level in LEVELS:
        jpeg = TrialPerturbation(PerturbationConfig(jpeg=level), jpeg_quality=JPEG_LEVELS[level]).corrupt(image)
        blur = TrialPerturbation(PerturbationConfig(blur=level), blur_sigma=BLUR_LEVELS[level]).corrupt(image)
        assert jpeg.shape == blur.shape == image.shape and jpeg.dtype == blur.dtype == np.uint8
        assert _psnr(jpeg, image) < previous["jpeg"] and _psnr(blur, image) < previous["blur"]
        previous = {"jpeg": _psnr(jpeg, image), "blur": _psnr(blur, image)}
        detail = np.abs(np.diff(blur.astype(np.float64), axis=1)).mean()
        assert detail < np.abs(np.diff(image.astype(np.float64), axis=1)).mean()
    flat = np.full((64, 64, 3), 128, dtype=np.uint8)
    drawn = TrialPerturbation(
        PerturbationConfig(noise="middle"), noise_sigma=NOISE_LEVELS["middle"], noise_rng=np.random.default_rng(0)
    )
    first, second = drawn.corrupt(flat), drawn.corrupt(flat)
    assert abs((first.astype(float) - 128).std() - NOISE_LEVELS["middle"]) < 0.2
    assert not np.array_equal(first, second)  # new noise in every frame
    again = TrialPerturbation(drawn.config, noise_sigma=5.0, noise_rng=np.random.default_rng(0))
    assert np.array_equal(again.corrupt(flat), first)  # from the trial's own stream
    assert TrialPerturbation(PerturbationConfig()).corrupt(image) is not None
    assert np.array_equal(TrialPerturbation(PerturbationConfig()).corrupt(image), image)


def test_a_trials_perturbation_seed_is_its_own_whatever_the_column_or_batch():
    from clipft.eval.protocol import trial_perturbation_seeds

    task = PAPER_TASKS["drawer-open"]
    assert trial_perturbation_seeds(0, task, [3, 4])[1] == trial_perturbation_seeds(0, task, [4])[0]
    assert trial_perturbation_seeds(0, task, [4]) != trial_perturbation_seeds(1, task, [4])
    assert trial_perturbation_seeds(0, task, [4]) != trial_perturbation_seeds(0, PAPER_TASKS["door-open"], [4])
    chair = REARRANGE_TASKS["chair-rearrangement"]  # 30-trial protocol sets: trial 31 repeats trial 1 of seed 1
    assert trial_perturbation_seeds(0, chair, [31]) == trial_perturbation_seeds(1, chair, [1])


def test_a_columns_perturbation_replaces_the_suites_and_corruptions_leave_the_fast_path():
    from clipft.control.sim_world import fast_render_options
    from clipft.eval.config import EvalConfig, ScorerConfig

    own = PerturbationConfig(jpeg="middle")
    clip = ScorerConfig(name="tiny", kind="clip", perturbation=own)
    suite = EvalConfig(
        tasks="drawer-open", scorers=[ScorerConfig(), clip], perturbation=PerturbationConfig(camera="low")
    )
    suite.validate()
    assert suite.column_perturbation(clip) is own
    assert suite.column_perturbation(suite.scorers[0]).camera == "low"
    assert suite.reference_path_columns() == [] and dataclasses.replace(
        suite, fast_render=True
    ).reference_path_columns() == ["tiny"]

    class Scorer:
        needs_images, image_size, crop = True, 112, [56, 28, 224, 196]

    assert fast_render_options(True, Scorer(), 224, PerturbationConfig(camera="high"))["view"].size == 112
    assert fast_render_options(True, Scorer(), 224, own) == {}
    with pytest.raises(ConfigError, match="perturbation is for kind clip columns"):
        ScorerConfig(name="Goal", kind="goal", perturbation=own).validate()
    with pytest.raises(ConfigError, match=r"scorer 'tiny': perturbation\.blur must be one of"):
        ScorerConfig(name="tiny", kind="clip", perturbation=PerturbationConfig(blur="x")).validate()


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["eval", "--perturbation.camera", "huge"], "argument --perturbation.camera: invalid choice: 'huge'"),
        (["collect", "--perturbation.noise=loud"], "argument --perturbation.noise: invalid choice: 'loud'"),
        (["collect", "--camera", "side"], "argument --camera: invalid choice: 'side'"),
    ],
)
def test_a_level_outside_the_choices_is_one_line(tmp_path, capsys, argv, expected):
    from test_bad_input import one_line_error

    from clipft.cli import main

    assert main([*argv, "--output", str(tmp_path / "out")]) == 2
    line = one_line_error(capsys)
    assert expected in line and f"clipft {argv[0]} --help" in line
    assert not (tmp_path / "out").exists()


def test_a_bad_level_in_a_suite_file_and_corruptions_of_a_view_are_one_line(tmp_path, capsys):
    from test_bad_input import one_line_error

    from clipft.cli import main

    suite = tmp_path / "suite.yaml"
    suite.write_text("tasks: drawer-open\nperturbation:\n  light: bright\n")
    assert main(["eval", str(suite), "--output", str(tmp_path / "out")]) == 2
    assert "--perturbation.light: cannot convert 'bright'" in one_line_error(capsys)
    argv = ["collect", "--task", "drawer-open", "--view-size", "112", "--perturbation.jpeg", "low"]
    assert main([*argv, "--output", str(tmp_path / "out")]) == 2
    assert "--perturbation jpeg low: noise, blur and jpeg corrupt the whole camera image" in one_line_error(capsys)
    assert not (tmp_path / "out").exists()


# ----------------------------------------------------------------------------- in the simulator


def _metaworld(perturbation=None, view=None, mesh_cell=0.0, task="drawer-open"):
    from clipft.sim.metaworld_scene import MetaWorldScene

    scene = MetaWorldScene(PAPER_TASKS[task], view=view, mesh_cell=mesh_cell, perturbation=perturbation)
    scene.reset(Variation(0, 3))
    return scene


def _move_arm(scenes, steps: int = 4, seed: int = 1) -> None:
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        action = rng.uniform(-1, 1, 3)
        for scene in scenes:
            scene.step(scene.controller_action(action), substeps=4)


def _segmentation(scene) -> np.ndarray:
    """(H, W) geom id of every pixel of the scene's whole camera image (-1: none), upright as ``render``."""
    import mujoco

    renderer = mujoco.Renderer(scene.env.model, scene.image_size, scene.image_size)
    try:
        renderer.enable_segmentation_rendering()
        renderer.update_scene(scene.env.data, camera=scene.camera)
        if scene.appearance is not None:
            scene.appearance.apply(renderer.scene)
        labels = renderer.render()
    finally:
        renderer.close()
    ids = np.where(labels[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM), labels[..., 0], -1)
    return ids[::-1, ::-1] if scene.flipped else ids


@pytest.mark.metaworld
def test_off_renders_todays_images_bit_for_bit():
    """All off is no perturbation at all (the scene, a model's view, the lockstep world, a twin), and a
    drawn perturbation with every kind off changes no pixel either."""
    from clipft.control.sim_world import SimWorld
    from clipft.sim.perturb import sample_perturbation
    from clipft.sim.scenes import make_scene

    off = PerturbationConfig()
    plain, switched_off = _metaworld(), _metaworld(off)
    view = ImageView(224, (56, 28, 224, 196), 112)
    plain_view, off_view = _metaworld(view=view, mesh_cell=0.004), _metaworld(off, view=view, mesh_cell=0.004)
    try:
        _move_arm([plain, switched_off, plain_view, off_view])
        assert switched_off.perturbation is None and switched_off.perturb([0, 1, 2]) is None
        reference = plain.render()
        assert np.array_equal(switched_off.render(), reference)
        assert np.array_equal(off_view.render(), plain_view.render())
        switched_off.appearance = sample_perturbation(off, [0, 1, 2], switched_off.perturbation_layout())
        assert np.array_equal(switched_off.render(), reference)
    finally:
        for scene in (plain, switched_off, plain_view, off_view):
            scene.close()
    images = []
    for perturbation in (None, off):
        world = SimWorld(PAPER_TASKS["drawer-open"], 2, view=view, mesh_cell=0.004, perturbation=perturbation)
        try:
            images.append(world.reset([Variation(0, 1), Variation(0, 2)]).images.copy())
            assert world.perturbations() == [None, None]
        finally:
            world.close()
    assert np.array_equal(*images)
    twins = [make_scene(REARRANGE_TASKS["box-rearrangement"], perturbation=p, image_size=96) for p in (None, off)]
    try:
        assert np.array_equal(*(twin.reset(Variation(0, 1)) and twin.render() for twin in twins))
    finally:
        for twin in twins:
            twin.close()


@pytest.mark.metaworld
def test_a_camera_perturbation_moves_the_tables_pixels_more_at_each_level():
    clean = _metaworld()
    scenes = {level: _metaworld(PerturbationConfig(camera=level)) for level in LEVELS}
    try:
        surfaces = clean.perturbation_layout().surfaces
        table = np.isin(_segmentation(clean), surfaces["table"])
        changed = []
        for level, scene in scenes.items():
            drawn = scene.perturb([0, 7, 3])
            assert np.linalg.norm(drawn.camera_shift) == pytest.approx(CAMERA_LEVELS[level][0])
            moved = np.isin(_segmentation(scene), surfaces["table"])
            changed.append((moved != table).mean())
            assert not np.array_equal(scene.render(), clean.render())
        assert 0 < changed[0] < changed[1] < changed[2]
        # the same random direction at every level: a larger level moves the camera further the same way
        shifts = [scene.appearance.camera_shift / CAMERA_LEVELS[level][0] for level, scene in scenes.items()]
        assert np.allclose(shifts[0], shifts[2])
    finally:
        for scene in (clean, *scenes.values()):
            scene.close()


@pytest.mark.metaworld
def test_light_and_colours_change_the_surfaces_as_drawn_and_leave_the_geometry():
    clean = _metaworld()
    lit, coloured = _metaworld(PerturbationConfig(light="middle")), _metaworld(PerturbationConfig(colours="high"))
    try:
        layout = clean.perturbation_layout()
        labels = _segmentation(clean)
        table = np.isin(labels, layout.surfaces["table"])
        image = clean.render().astype(np.float64)
        light = lit.perturb([0, 1, 0])
        brighter = lit.render().astype(np.float64)[table].mean() > image[table].mean()
        assert brighter == (light.light_scale > 1) and abs(light.light_scale - 1) == pytest.approx(
            LIGHT_LEVELS["middle"][0]
        )
        assert np.array_equal(_segmentation(lit), labels)  # the same geometry, lit otherwise
        drawn = coloured.perturb([0, 1, 0])
        colour = drawn.surface_colours["table"][1]
        after = coloured.render().astype(np.float64)
        ratios = after[table].mean(axis=0) / image[table].mean(axis=0)  # the wood's texture, tinted
        assert list(np.argsort(ratios)) == list(np.argsort(colour)) and ratios.min() < 0.95
        others = ~np.isin(labels, np.concatenate(list(layout.surfaces.values())))
        assert np.array_equal(after[others], image[others])  # the robot and the drawer keep their colours
    finally:
        for scene in (clean, lit, coloured):
            scene.close()


@pytest.mark.metaworld
@pytest.mark.parametrize("task", ["drawer-open", "door-open"])
def test_distractors_add_pixels_only_off_the_robots_workspace(task):
    """Distractors stand in view and hide nothing of the robot, the object or its fixture, while the arm moves."""
    clean = _metaworld(task=task)
    scene = _metaworld(PerturbationConfig(distractors="high", camera="middle"), task=task)
    moved = _metaworld(PerturbationConfig(camera="middle"), task=task)
    try:
        drawn = scene.perturb([0, 4, 1])
        moved.perturb([0, 4, 1])  # the same camera without distractors
        assert len(drawn.distractors) >= 2 and drawn.distractors_wanted == DISTRACTOR_LEVELS["high"][0]
        layout = clean.perturbation_layout()
        surfaces = np.concatenate(list(layout.surfaces.values()))
        for _ in range(3):
            labels = _segmentation(moved)
            with_distractors, without = scene.render(), moved.render()
            changed = (with_distractors != without).any(axis=2)
            assert changed.sum() > 20  # they are in view
            assert np.isin(labels[changed], surfaces).all()  # ... and cover only table, floor and walls
            _move_arm([scene, moved], steps=6, seed=_)
        x0, x1, y0, y1, top = layout.table
        for item in drawn.distractors:
            assert x0 <= item.position[0] <= x1 and y0 <= item.position[1] <= y1 and item.position[2] > top
    finally:
        for each in (clean, scene, moved):
            each.close()


@pytest.mark.metaworld
def test_a_perturbed_scene_must_draw_its_perturbation_before_it_renders():
    scene = _metaworld(PerturbationConfig(light="low"))
    try:
        with pytest.raises(RuntimeError, match="only after perturb"):
            scene.render()
        scene.perturb([1, 2, 3])
        scene.render()
        scene.reset(Variation(0, 4))
        with pytest.raises(RuntimeError, match="only after perturb"):
            scene.render()
    finally:
        scene.close()
    with pytest.raises(ValueError, match="whole camera image, not a model's view"):
        _metaworld(PerturbationConfig(noise="low"), view=ImageView(224, (), 112))


@pytest.mark.metaworld
def test_the_fixed_part_drawn_once_stays_exact_under_scene_perturbations():
    """The fast path's lockstep renderer keeps each trial's fixed part with its camera, lights, colours and
    distractors: bit for bit the whole perturbed scene, also after a perturbation is drawn anew."""
    from clipft.sim.metaworld_scene import MetaWorldScene

    perturbation = PerturbationConfig(camera="high", light="middle", colours="middle", distractors="high")
    view = ImageView(224, (56, 28, 224, 196), 112)
    worlds, (parts, whole) = lockstep_pair("drawer-open", 2, perturbation)
    images = [np.zeros((2, 112, 112, 3), dtype=np.uint8) for _ in range(2)]
    rng = np.random.default_rng(0)
    try:
        for step in range(8):
            if step == 4:  # the same variations, new perturbations: the fixtures stay, the fixed parts change
                for scenes in worlds:
                    for trial, scene in enumerate(scenes):
                        scene.perturb([0, 9, trial + 10])
            parts.render(range(2), images[0])
            whole.render(range(2), images[1])
            whole._composite[:] = False
            assert np.array_equal(images[0], images[1])
            action = rng.uniform(-1, 1, 3)
            for scene in worlds[0] + worlds[1]:
                scene.step(scene.controller_action(action), substeps=4)
        assert parts._composite.all()
        unperturbed = MetaWorldScene(PAPER_TASKS["drawer-open"], view=view, mesh_cell=0.004)
        unperturbed.reset(Variation.for_episode(0, 0))
        unperturbed.step(np.zeros(4))
        assert not np.array_equal(images[0][0], unperturbed.render())
        unperturbed.close()
    finally:
        for renderer in (parts, whole):
            renderer.close()
        for scene in worlds[0] + worlds[1]:
            scene.close()


@pytest.mark.metaworld
def test_a_trial_looks_the_same_in_every_batch_and_on_both_paths():
    """Trial 3 rendered in a batch of trials 2-3 and alone: the same perturbed image; its model's view on
    the fast path shows the same perturbed scene as the whole image cropped and resized."""
    from clipft.control.sim_world import SimWorld
    from clipft.eval.protocol import trial_perturbation_seeds, trial_variation
    from clipft.preprocess import crop_and_resize

    task = PAPER_TASKS["drawer-open"]
    perturbation = PerturbationConfig(camera="middle", distractors="middle", light="low")

    def world(trials, **options):
        return SimWorld(
            task,
            len(trials),
            perturbation=perturbation,
            perturbation_seeds=trial_perturbation_seeds(0, task, trials),
            **options,
        ), [trial_variation(0, trial, task) for trial in trials]

    images, summaries = [], []
    for trials in ([2, 3], [3]):
        simulated, variations = world(trials)
        try:
            images.append(simulated.reset(variations).images[-1].copy())
            summaries.append(simulated.perturbations()[-1])
        finally:
            simulated.close()
    assert np.array_equal(images[0], images[1]) and summaries[0] == summaries[1]
    assert summaries[0]["levels"] == {"camera": "middle", "light": "low", "distractors": "middle"}
    view = ImageView(224, (56, 28, 224, 196), 112)
    fast, variations = world([3], view=view, mesh_cell=0.004)
    try:
        seen = fast.reset(variations).images[0].astype(np.float64)
    finally:
        fast.close()
    reference = np.asarray(crop_and_resize(images[0], list(view.crop), 112), dtype=np.float64)
    assert np.abs(seen - reference).mean() < 6  # as the unperturbed fast path (test_model_view.py)


@pytest.mark.metaworld
def test_every_column_batch_and_worker_sees_the_same_perturbed_trial(tmp_path):
    """Two CLIP columns whose signal depends on every pixel, with scene perturbations and JPEG: the records
    (distances and the drawn perturbation) are the same in batches of 2 and 1 and on two workers, and every
    column of a trial drew the same perturbation."""
    from clipft.eval.config import EvalConfig, ScorerConfig
    from clipft.eval.evaluate import evaluate
    from clipft.models import ModelConfig

    model = ModelConfig(architecture="clipft-tiny-p16-112")
    suite = EvalConfig(
        tasks="drawer-open",
        trials=3,
        steps=8,
        lockstep=2,
        image_size=64,
        substeps=2,
        fast_render=True,
        threads=1,
        perturbation=PerturbationConfig(camera="middle", distractors="middle", jpeg="middle"),
        scorers=[
            ScorerConfig(name="tiny", kind="clip", model=model),
            ScorerConfig(name="tiny again", kind="clip", model=model, perturbation=PerturbationConfig(camera="middle")),
            ScorerConfig(name="Goal", kind="goal"),
        ],
        output=str(tmp_path / "batches"),
    )

    def records(folder):
        lines = (folder / "episodes.jsonl").read_text().splitlines()
        return sorted((json.loads(line) for line in lines), key=lambda row: (row["scorer"], row["trial"]))

    evaluate(suite, progress_factory=Progress())
    evaluate(
        dataclasses.replace(suite, lockstep=1, workers=2, output=str(tmp_path / "workers")), progress_factory=Progress()
    )
    assert records(tmp_path / "batches") == records(tmp_path / "workers")
    by_column = {}
    for record in records(tmp_path / "batches"):
        by_column.setdefault(record["scorer"], {})[record["trial"]] = record["perturbation"]
    assert by_column["tiny"] == by_column["Goal"]
    assert all(
        by_column["tiny"][trial]["camera_shift_m"] == by_column["tiny again"][trial]["camera_shift_m"]
        for trial in range(3)
    )
    assert "jpeg_quality" in by_column["tiny"][0] and "jpeg_quality" not in by_column["tiny again"][0]
    assert len({json.dumps(by_column["tiny"][trial]) for trial in range(3)}) == 3  # each trial its own
    import draccus

    saved = draccus.parse(EvalConfig, config_path=str(tmp_path / "batches" / "config.yaml"), args=[])
    assert saved.perturbation == suite.perturbation and saved.scorers[1].perturbation == PerturbationConfig(
        camera="middle"
    )


@pytest.mark.metaworld
def test_the_twins_take_every_kind():
    from clipft.sim.scenes import make_scene

    for name in REARRANGE_TASKS:
        clean = make_scene(REARRANGE_TASKS[name], image_size=96)
        clean.reset(Variation(0, 2))
        reference = clean.render()
        clean.close()
        for kind in KINDS:
            scene = make_scene(REARRANGE_TASKS[name], image_size=96, perturbation=PerturbationConfig(**{kind: "high"}))
            try:
                scene.reset(Variation(0, 2))
                drawn = scene.perturb([0, 3, 2])
                if kind == "distractors":
                    assert drawn.distractors
                assert not np.array_equal(scene.render(), reference), (name, kind)
            finally:
                scene.close()


@pytest.mark.metaworld
def test_collect_randomises_each_rollouts_images_and_records_it(tmp_path):
    """Domain randomisation: the same rollouts (moves, positions, labels) with other images, the levels in
    meta/clipft.json and the card, and a resume with other levels refused."""
    import pandas as pd

    from clipft.collect.collector import collect
    from clipft.collect.config import CollectConfig
    from clipft.collect.dataset import DatasetMeta

    base = CollectConfig(task="drawer-open", samples=30, image_size=64, episode_steps=120, workers=1)
    randomised = dataclasses.replace(
        base,
        output=str(tmp_path / "randomised"),
        perturbation=PerturbationConfig(camera="middle", colours="low", jpeg="middle"),
    )
    collect(dataclasses.replace(base, output=str(tmp_path / "plain")), progress_factory=Progress())
    collect(randomised, progress_factory=Progress())

    def frames(folder):
        return pd.concat(pd.read_parquet(path) for path in sorted((folder / "drawer-open").glob("data/*/*.parquet")))

    plain, other = frames(tmp_path / "plain"), frames(tmp_path / "randomised")
    assert np.allclose(np.stack(plain["y"]), np.stack(other["y"]))  # the rollouts are the same ...
    images = [[row["bytes"] for row in table["observation.image"]] for table in (plain, other)]
    assert all(a != b for a, b in zip(*images, strict=True))  # ... seen otherwise
    root = tmp_path / "randomised" / "drawer-open"
    meta = DatasetMeta.read(root)
    assert meta.perturbation == {"camera": "middle", "colours": "low", "jpeg": "middle"}
    card = (root / "README.md").read_text()
    assert "| domain randomisation (`--perturbation`) | camera middle, colours low, jpeg middle:" in card
    reproduce = (
        "--perturbation.camera middle --perturbation.colours low --perturbation.jpeg middle --episode-steps 120`"
    )
    assert reproduce in card  # and the spec's episode length, which is not the default
    assert DatasetMeta.read(tmp_path / "plain" / "drawer-open").perturbation == {}
    again = dataclasses.replace(randomised, samples=40, resume=True, perturbation=PerturbationConfig(camera="high"))
    with pytest.raises(ConfigError, match="was collected with --perturbation"):
        collect(again, progress_factory=Progress())

"""The PPO baseline: policy inputs, config, smoke training, save/load/resume, and its eval column."""

from __future__ import annotations

import json
import math
import os
import signal

import gymnasium as gym
import numpy as np
import pytest
from conftest import Progress

from clipft.baseline.config import PPOConfig
from clipft.errors import ConfigError


def test_policy_inputs_are_the_papers_vector():
    from clipft.baseline.env import policy_inputs

    inputs = policy_inputs(2, 6, [0.1, 0.7, 0.15], [0.0, 0.6, 0.2], [0.1, 0.71, 0.15], [0.01, 0.6, 0.21])
    expected = [2 / 6, 0.1, 0.7, 0.15, 0.0, 0.6, 0.2, 0.1, 0.71, 0.15, 0.01, 0.6, 0.21]
    assert inputs.dtype == np.float32 and inputs.shape == (13,)
    np.testing.assert_allclose(inputs, expected, rtol=1e-6)
    batch = policy_inputs(6, 6, np.ones((3, 3)), 2 * np.ones((3, 3)), 3 * np.ones((3, 3)), 4 * np.ones((3, 3)))
    np.testing.assert_allclose(batch, np.tile([1.0] + [1] * 3 + [2] * 3 + [3] * 3 + [4] * 3, (3, 1)))


@pytest.mark.parametrize(
    "change, key",
    [
        ({"episodes": 0}, "episodes"),
        ({"update_steps": 1001}, "multiple of envs"),
        ({"batch_size": 1}, "batch_size"),
        ({"gamma": 1.5}, "gamma"),
        ({"critic_learning_rate": 0.0}, "critic_learning_rate"),
        ({"tasks": "drawer-opne"}, "valid tasks"),
    ],
)
def test_bad_ppo_settings_are_named(change, key):
    config = PPOConfig(**change)
    with pytest.raises(ValueError, match=key):
        config.validate()


def test_ppo_help_has_every_field(capsys):
    from clipft.cli import main

    with pytest.raises(SystemExit):
        main(["baseline", "ppo", "--help"])
    text = capsys.readouterr().out
    assert "--critic_learning_rate" in text and "K_epochs" in text


@pytest.mark.metaworld
def test_environment_gives_the_inputs_of_the_scene():
    from clipft.baseline.env import MultiTaskEnv
    from clipft.tasks import resolve_tasks

    tasks = resolve_tasks("drawer-open,window-close")
    env = MultiTaskEnv(tasks, env_index=1, env_count=2, seed=1000, episode_steps=3, substeps=8)
    inputs, _ = env.reset()
    assert env.task.name == "window-close" and env.episode_plan(0)[1].index == 1  # env 1 starts on task 2
    raw = env._env._get_obs()
    hand, handle = raw[0:3], raw[4:7]
    np.testing.assert_allclose(inputs, [2 / 2, *handle, *hand, *handle, *hand], rtol=1e-6, atol=1e-7)
    inputs, reward, terminated, truncated, _ = env.step(np.array([1.0, 0.0, 0.0]))
    raw = env._env._get_obs()
    np.testing.assert_allclose(inputs[1:7], [*raw[4:7], *raw[0:3]], rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(inputs[7:], [*handle, *hand], rtol=1e-6, atol=1e-7)
    assert inputs[4] > hand[0] and not terminated and not truncated and reward > 0
    env.step(np.zeros(3))
    *_, truncated, _ = env.step(np.zeros(3))
    assert truncated and env.completed == 1 and env.finished[0]["task"] == "window-close"
    env.reset()
    assert env.task.name == "drawer-open" and env.episode_plan(1)[1].index == 3
    env.close()


def small_run(output, **changes) -> PPOConfig:
    config = PPOConfig(
        output=str(output),
        tasks="drawer-open,window-close",
        episodes=12,
        episode_steps=200,
        envs=2,
        update_steps=800,
        epochs=10,
        substeps=2,
        checkpoint_every=100,
    )
    for key, value in changes.items():
        setattr(config, key, value)
    return config


@pytest.mark.metaworld
def test_smoke_training_is_interrupted_saved_and_resumed(tmp_path):
    from clipft.baseline.policy import PaperPPO, load_policy
    from clipft.baseline.ppo import latest_checkpoint, train_ppo
    from clipft.train.run_folder import CHECKPOINTS

    config = small_run(tmp_path / "run")
    interrupt = Progress(on_update=lambda updates: updates == 1 and os.kill(os.getpid(), signal.SIGINT))
    first = train_ppo(config, progress_factory=interrupt)
    assert not first.complete and first.episodes == 4 and first.timesteps == 800 and first.policy is None
    checkpoint = latest_checkpoint(tmp_path / "run")
    assert checkpoint.name == "episode-0000004"
    state = json.loads((checkpoint / "state.json").read_text())
    assert state == {"episodes": 4, "timesteps": 800, "updates": 1, "env_episodes": [2, 2]}
    saved = PaperPPO.load(checkpoint / "model.zip", device="cpu")
    assert saved.num_timesteps == 800
    with pytest.raises(ConfigError, match="--resume"):
        train_ppo(small_run(tmp_path / "run"), progress_factory=Progress())
    with pytest.raises(ConfigError, match="other settings"):
        train_ppo(small_run(tmp_path / "run", resume=True, gamma=0.9), progress_factory=Progress())

    resumed = train_ppo(small_run(tmp_path / "run", resume=True), progress_factory=Progress())
    assert resumed.complete and resumed.episodes == 12 and resumed.timesteps == 2400
    rows = [json.loads(line) for line in (tmp_path / "run" / "metrics.jsonl").read_text().splitlines()]
    assert [row["episodes"] for row in rows] == [4, 8, 12]
    assert {"success", "return", "steps_per_s", "train/value_loss", "success/drawer-open"} <= set(rows[-1])
    assert (tmp_path / "run" / "metrics.csv").is_file() and (tmp_path / "run" / "config.yaml").is_file()
    assert [path.name for path in sorted((tmp_path / "run" / CHECKPOINTS).iterdir())] == [
        "episode-0000004",
        "episode-0000012",
    ]

    policy = load_policy(resumed.policy)
    assert policy.clipft_meta["tasks"] == ["drawer-open", "window-close"]
    groups = {group["name"]: group["lr"] for group in policy.policy.optimizer.param_groups}
    assert groups == {"actor": 1e-3, "critic": 3e-4}  # Table 2, kept through save and load
    assert type(policy.policy.action_net[-1]).__name__ == "Tanh"
    assert [
        layer.out_features for layer in policy.policy.mlp_extractor.policy_net if hasattr(layer, "out_features")
    ] == [
        128,
        128,
    ]
    assert [
        layer.out_features for layer in policy.policy.mlp_extractor.value_net if hasattr(layer, "out_features")
    ] == [
        128,
        128,
    ]
    inputs = np.zeros((5, 13), dtype=np.float32)
    actions, _ = policy.predict(inputs, deterministic=True)
    assert actions.shape == (5, 3) and np.all(np.abs(actions) <= 1)
    import stable_baselines3

    plain = stable_baselines3.PPO.load(resumed.policy, device="cpu")  # sb3's own loader reads it too
    np.testing.assert_allclose(plain.predict(inputs, deterministic=True)[0], actions)
    assert not math.isnan(resumed.success)


@pytest.mark.metaworld
def test_resume_drops_the_metrics_rows_logged_after_its_checkpoint(tmp_path):
    """A run killed after update 3 with its newest checkpoint at update 1 left rows 2 and 3 (and a
    cut line); the resume redoes updates 2 and 3 from the checkpoint, and each update is listed once."""
    import csv

    from clipft.baseline.ppo import latest_checkpoint, train_ppo

    run = tmp_path / "run"
    interrupt = Progress(on_update=lambda updates: updates == 1 and os.kill(os.getpid(), signal.SIGINT))
    assert train_ppo(small_run(run), progress_factory=interrupt).episodes == 4
    assert json.loads((latest_checkpoint(run) / "state.json").read_text())["updates"] == 1
    metrics = run / "metrics.jsonl"
    (first,) = [json.loads(line) for line in metrics.read_text().splitlines()]
    killed = [{**first, "update": update, "episodes": 4 * update, "success": -1.0} for update in (2, 3)]
    metrics.write_text(metrics.read_text() + "".join(json.dumps(row) + "\n" for row in killed) + '{"update": 4, "ep')

    assert train_ppo(small_run(run, resume=True), progress_factory=Progress()).complete
    rows = [json.loads(line) for line in metrics.read_text().splitlines()]
    assert [(row["update"], row["episodes"]) for row in rows] == [(1, 4), (2, 8), (3, 12)]
    assert rows[0] == first and all(row["success"] != -1.0 for row in rows)  # the killed run's rows are gone
    with (run / "metrics.csv").open() as stream:
        assert [int(row["update"]) for row in csv.DictReader(stream)] == [1, 2, 3]


@pytest.fixture(scope="module")
def trained_policy(tmp_path_factory):
    from clipft.cli import main

    output = tmp_path_factory.mktemp("ppo") / "run"
    arguments = ["baseline", "ppo", f"--output={output}", "--tasks=window-close,drawer-open", "--episodes=2"]
    arguments += ["--episode-steps", "50", "--envs=2", "--update_steps=100", "--epochs=2"]
    assert main(arguments) == 0
    return output / "policy.zip"


def eval_suite(output, policy, **changes):
    from clipft.eval.config import EvalConfig, ScorerConfig

    config = EvalConfig(
        tasks="window-close",
        trials=3,
        steps=25,
        lockstep=2,
        output=str(output),
        scorers=[ScorerConfig(name="Goal", kind="goal"), ScorerConfig(name="PPO", kind="ppo", policy=str(policy))],
    )
    for key, value in changes.items():
        setattr(config, key, value)
    return config


@pytest.mark.metaworld
def test_eval_has_a_ppo_column_on_the_same_trials(tmp_path, trained_policy):
    from clipft.baseline.rollout import run_policy_trials
    from clipft.eval.evaluate import evaluate
    from clipft.eval.protocol import trial_variation
    from clipft.tasks import resolve_tasks

    results = evaluate(eval_suite(tmp_path / "run", trained_policy), progress_factory=Progress())
    assert results["complete"] and set(results["success"]["window-close"]) == {"Goal", "PPO"}
    records = [json.loads(line) for line in (tmp_path / "run" / "episodes.jsonl").read_text().splitlines()]
    ppo = sorted((row for row in records if row["scorer"] == "PPO"), key=lambda row: row["trial"])
    goal = sorted((row for row in records if row["scorer"] == "Goal"), key=lambda row: row["trial"])
    assert [row["trial"] for row in ppo] == [0, 1, 2]
    for mine, oracle in zip(ppo, goal, strict=True):  # same variations, same starting handle distance
        assert (mine["variation_seed"], mine["variation_index"]) == (
            oracle["variation_seed"],
            oracle["variation_index"],
        )
        assert mine["initial_distance"] == pytest.approx(oracle["initial_distance"])
        assert set(mine) == set(oracle) - {"probe_signal", "gradient_signal"}  # a policy's moves are no controller's
    assert "| Task | Goal | PPO |" in (tmp_path / "run" / "table.md").read_text()
    task = resolve_tasks("window-close")[0]
    again = run_policy_trials(trained_policy, task, [trial_variation(0, trial) for trial in (0, 1)], 25)
    assert again.distance[:, -1] == pytest.approx([row["final_distance"] for row in ppo[:2]])  # deterministic


@pytest.mark.metaworld
def test_stochastic_ppo_actions_are_sampled_per_trial_and_repeat(trained_policy):
    from clipft.baseline.policy import load_policy, policy_actions
    from clipft.eval.protocol import trial_rngs

    policy = load_policy(trained_policy)
    inputs = np.random.default_rng(0).uniform(-0.5, 0.5, size=(2, 13)).astype(np.float32)
    mean = policy_actions(policy, inputs)
    sampled = policy_actions(policy, inputs, trial_rngs(0, "window-close", "PPO", [0, 1]))
    again = policy_actions(policy, inputs, trial_rngs(0, "window-close", "PPO", [0, 1]))
    alone = policy_actions(policy, inputs[1:], trial_rngs(0, "window-close", "PPO", [1]))
    assert sampled.shape == (2, 3) and np.abs(sampled).max() <= 1.0
    assert not np.allclose(sampled, mean)  # the Gaussian is sampled
    np.testing.assert_allclose(sampled, again)  # reproducible
    np.testing.assert_allclose(sampled[1], alone[0])  # a trial's draws are its own, whatever its batch
    assert np.abs(sampled - mean).max() < 6 * float(policy.policy.log_std.exp().max())


@pytest.mark.metaworld
def test_bad_ppo_columns_fail_before_any_trial(tmp_path, trained_policy):
    from clipft.eval.evaluate import evaluate

    with pytest.raises(ConfigError, match="is not a file"):
        evaluate(eval_suite(tmp_path / "a", tmp_path / "missing.zip"), progress_factory=Progress())
    with pytest.raises(ConfigError, match="not on door-open"):
        evaluate(eval_suite(tmp_path / "b", trained_policy, tasks="door-open"), progress_factory=Progress())
    broken = tmp_path / "broken.zip"
    broken.write_bytes(b"not a zip")
    with pytest.raises(ConfigError, match="not a stable-baselines3 policy"):
        evaluate(eval_suite(tmp_path / "c", broken), progress_factory=Progress())
    with pytest.raises(ConfigError, match="substeps=8"):  # trained with the paper's 0.1 s control step
        evaluate(eval_suite(tmp_path / "d", trained_policy, substeps=1), progress_factory=Progress())
    for name in ("a", "b", "c", "d"):
        assert not (tmp_path / name / "episodes.jsonl").exists()


@pytest.mark.metaworld
def test_ppo_benchmark_reports_training_and_physics_rates():
    from clipft.bench import measure_ppo

    result = measure_ppo(envs=2, updates=1, epochs=1, tasks="window-close", update_steps=200, substeps=2)
    for key in ("physics_only_steps_per_s", "rollout_steps_per_s", "training_steps_per_s", "full_run_minutes"):
        assert result[key] > 0, key
    assert result["full_run_steps"] == 3000 * 500


@pytest.mark.parametrize(
    "change, key",
    [
        ({"reward": "none"}, "set --reach-weight > 0"),
        ({"reward": "noise"}, "noise_sigma must be > 0 with reward noise"),
        ({"noise_sigma": 0.1}, "noise_sigma must be > 0 with reward noise and 0 otherwise"),
        ({"reach_weight": -1.0}, "reach_weight must be >= 0"),
    ],
)
def test_bad_reward_settings_are_named(change, key):
    with pytest.raises(ValueError, match=key):
        PPOConfig(**change).validate()


class _Reach(gym.Env):
    """A fake environment whose hand-to-object distance is ``distances[k]`` after step k, reward 3."""

    observation_space = gym.spaces.Box(0, 1, (1,), np.float32)
    action_space = gym.spaces.Box(-1, 1, (1,), np.float32)

    def __init__(self, distances):
        self.distances, self.finished = distances, []

    def reset(self, *, seed=None, options=None):
        self.index = 0
        return np.zeros(1, np.float32), {"reach_distance": self.distances[0]}

    def step(self, action):
        self.index += 1
        truncated = self.index == len(self.distances) - 1
        if truncated:
            self.finished.append({"task": "x"})
        return np.zeros(1, np.float32), 3.0, False, truncated, {"reach_distance": self.distances[self.index]}


def test_reach_shaping_noise_and_the_learners_stats():
    from clipft.baseline.rewards import NoiseReward, ReachShaping, RewardStats

    distances = [0.3, 0.25, 0.26, 0.1]
    env = RewardStats(ReachShaping(_Reach(distances), weight=2.0, gamma=0.9))
    env.reset()
    rewards = [env.step(np.zeros(1))[1] for _ in range(3)]
    expected = [3 + 2 * (0.9 * before - after) for before, after in zip(distances[:-1], distances[1:], strict=True)]
    np.testing.assert_allclose(rewards, expected)
    stats = env.unwrapped.finished[-1]
    assert stats["reward_mean"] == pytest.approx(np.mean(expected)) and "model_reward_std" not in stats
    noisy = RewardStats(NoiseReward(_Reach(distances * 100), 0.5, np.random.default_rng(0)))
    noisy.reset()
    rewards = [noisy.step(np.zeros(1))[1] for _ in range(399)]
    assert 0.45 < np.std(rewards) < 0.55 and abs(np.mean(rewards)) < 0.1  # the environment's 3 is replaced
    stats = noisy.unwrapped.finished[-1]
    assert stats["model_reward_std"] == pytest.approx(np.std(rewards)) == pytest.approx(stats["reward_std"])


@pytest.mark.metaworld
def test_the_sparse_reward_and_reach_distance_come_from_the_scene():
    from clipft.baseline.env import MultiTaskEnv
    from clipft.tasks import resolve_tasks

    env = MultiTaskEnv(resolve_tasks("drawer-open"), 0, 1, seed=1000, episode_steps=40, substeps=8, reward="sparse")
    _, info = env.reset()
    raw = env._env._get_obs()
    assert info["reach_distance"] == pytest.approx(float(np.linalg.norm(raw[4:7] - raw[0:3])))
    _, reward, *_, info = env.step(np.array([0.0, 1.0, 0.0]))
    raw = env._env._get_obs()
    assert reward == 0.0 and info["reach_distance"] == pytest.approx(float(np.linalg.norm(raw[4:7] - raw[0:3])))
    # the drawer pulled open by hand: the step that ends in success is rewarded 1
    env.reset()
    env._env.data.qpos[9] = -0.2  # the drawer's slide joint, past its success distance
    _, reward, *_ = env.step(np.zeros(3))
    offset = env._env._target_pos - env._env._get_obs()[4:7]
    assert env.task.success_distance_of(tuple(offset)) <= env.task.success_distance and reward == 1.0
    env.close()


@pytest.mark.metaworld
@pytest.mark.parametrize(
    "reward, flags",
    [
        ("metaworld", []),
        ("sparse", []),
        ("none", ["--reach-weight=2"]),
        ("noise", ["--noise-sigma=0.05", "--reach-weight=2"]),
        ("clip", ["--reach-weight=2"]),
        ("clip_progress", []),
    ],
)
def test_ppo_trains_on_each_reward_form(reward, flags, tiny_weights, tmp_path):
    from clipft.baseline.policy import load_policy
    from clipft.cli import main

    output = tmp_path / "run"
    arguments = ["baseline", "ppo", f"--output={output}", "--tasks=drawer-open", "--episodes=2", f"--reward={reward}"]
    arguments += ["--episode-steps=20", "--envs=2", "--update_steps=40", "--epochs=2", "--substeps=2", *flags]
    if reward.startswith("clip"):
        arguments += [f"--reward-model.pretrained={tiny_weights}", "--reward-image-size=64"]
    assert main(arguments) == 0
    row = json.loads((output / "metrics.jsonl").read_text().splitlines()[-1])
    assert row["episodes"] == 2 and row["reward_std"] >= 0
    assert ("model_reward_std" in row) == (reward in ("noise", "clip", "clip_progress"))
    if reward == "noise":
        assert 0.025 < row["model_reward_std"] < 0.075
    if reward in ("metaworld", "none", "noise", "clip"):
        assert row["reward_std"] > 0  # a reward that varies: MetaWorld's, the reach term, noise, the model
    meta = load_policy(output / "policy.zip").clipft_meta
    assert meta["reward"] == reward and meta["reach_weight"] == (2.0 if flags and "reach" in flags[-1] else 0.0)

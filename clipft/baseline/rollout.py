"""Evaluation trials of a trained PPO policy: K trials at once in a ``SimWorld``, no rendering.

``clipft eval`` runs these for a ``kind: ppo`` column, on the same variations as the other columns.
"""

from __future__ import annotations

import numpy as np
from stable_baselines3 import PPO

from clipft.baseline.env import policy_inputs
from clipft.baseline.policy import load_policy, policy_actions
from clipft.sim.metaworld_scene import Variation
from clipft.tasks import TaskSpec


def run_policy_trials(
    policy,
    task: TaskSpec,
    variations: list[Variation],
    steps: int,
    stop=None,
    substeps: int | None = None,
    rngs: list[np.random.Generator] | None = None,
):
    """K trials of the policy in a SimWorld, no rendering: deterministic (the Gaussian's mean), or,
    given ``rngs`` (one numpy Generator per trial), stochastic: mean + std * N(0, 1) drawn from the
    trial's own generator and clipped to [-1, 1], as the policy acted in training.

    ``steps`` control steps of ``substeps`` MetaWorld steps each (None: the policy's training value).

    Returns clipft.control.closed_loop.TrialRecords with the controller's success bookkeeping
    (None if ``stop`` was raised). ``policy`` is a loaded PaperPPO or a path.
    """
    from clipft.control.closed_loop import TrialRecords
    from clipft.control.sim_world import SimWorld

    if not isinstance(policy, PPO):
        policy = load_policy(policy)
    trained = policy.clipft_meta["tasks"]
    number = trained.index(task.name) + 1
    substeps = policy.clipft_meta.get("substeps", 1) if substeps is None else substeps
    world = SimWorld(task, len(variations), render=False, steps=steps, substeps=substeps)
    try:
        observation = world.reset(variations)
        before = observation
        distances = [observation.success_distance]
        metaworld_any = np.zeros(world.trials, dtype=bool)
        for _ in range(steps):
            if stop:
                return None
            inputs = policy_inputs(
                number, len(trained), observation.object, observation.robot, before.object, before.robot
            )
            actions = policy_actions(policy, inputs, rngs)
            before = observation
            world.act(np.asarray(actions, dtype=np.float64))
            observation = world.observe()
            distances.append(observation.success_distance)
            metaworld_any |= observation.metaworld_success
    finally:
        world.close()
    distance = np.stack(distances, axis=1)
    return TrialRecords(
        distance=distance,
        success_any=(distance <= task.success_distance).any(axis=1),
        success_final=distance[:, -1] <= task.success_distance,
        metaworld_success_any=metaworld_any,
        metaworld_success_final=observation.metaworld_success,
    )

"""A/B of one collection step with and without MetaWorld's reward (the behaviour policy included).

    OMP_NUM_THREADS=1 python scripts/ab_collect_step.py --task window-open --steps 1500 --repeats 4

Both arms run alternately in one process on the same rollout (behaviour policy of rollout 0, MT1 seed
0, variation 1) and report the median thread CPU ms per step: CPU time, so that other jobs on the
machine change the ratio less than wall time would.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from clipft.collect.config import CollectConfig
from clipft.collect.episodes import behaviour_policy
from clipft.sim.metaworld_scene import MetaWorldScene, Variation
from clipft.tasks import PAPER_TASKS


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", default="window-open", choices=sorted(PAPER_TASKS))
    parser.add_argument("--steps", type=int, default=1500)
    parser.add_argument("--repeats", type=int, default=4)
    args = parser.parse_args()
    task = PAPER_TASKS[args.task]
    scene = MetaWorldScene(task, max_steps=args.steps * 2 * args.repeats + 10)

    def run(evaluate: bool) -> float:
        policy = behaviour_policy(task, CollectConfig(task=args.task), 0)
        observation = scene.reset(Variation(0, 1))
        policy.reset(observation)
        start = time.thread_time()
        for _ in range(args.steps):
            observation, _ = scene.step(policy.act(observation), evaluate=evaluate)
        return (time.thread_time() - start) / args.steps * 1e3

    times: dict[bool, list[float]] = {True: [], False: []}
    for _ in range(args.repeats):
        for evaluate in (True, False):
            times[evaluate].append(run(evaluate))
    scene.close()
    with_reward, without = np.median(times[True]), np.median(times[False])
    print(
        f"{args.task}: policy + step, CPU ms a step: with the reward {with_reward:.3f}, "
        f"without {without:.3f}: {with_reward / without:.2f} x"
    )


if __name__ == "__main__":
    main()

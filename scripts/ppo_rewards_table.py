"""The table of PPO on each reward form (docs/results.md): success of each run's policy beside its training.

Usage: python scripts/ppo_rewards_table.py TASK [TASK ...]
Reads outputs/eval/ppo-rewards-TASK/results.json (``clipft eval eval/ppo-rewards-TASK.yaml``) and each
run's outputs/ppo-rewards/TASK/NAME/metrics.jsonl; prints one markdown table a task.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import yaml


def metrics(run: Path) -> list[dict]:
    return [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines() if line.strip()]


def table(task: str) -> str:
    suite = yaml.safe_load(Path(f"eval/ppo-rewards-{task}.yaml").read_text())
    results = json.loads(Path(suite["output"], "results.json").read_text())["success"][task]
    lines = [
        f"| {task}, {suite['trials']} trials | success, any step (95% interval) | training success, last 100 episodes "
        "| MetaWorld return, last update | model term a step (std) | training |",
        "|---|---|---|---|---|---|",
    ]
    for scorer in suite["scorers"]:
        run = Path(scorer["policy"]).parent
        rows = metrics(run)
        cell = results[scorer["name"]]
        low, high = cell["success_any_ci95"]
        term = [row["model_reward_std"] for row in rows if "model_reward_std" in row]
        steps = [
            row["timesteps"] - before
            for row, before in zip(rows, [0] + [r["timesteps"] for r in rows[:-1]], strict=True)
        ]
        seconds = sum(count / row["steps_per_s"] for count, row in zip(steps, rows, strict=True))
        lines.append(
            f"| {scorer['name'].removeprefix('PPO, ')} | {cell['success_any']:.2f} ({low:.2f}-{high:.2f}) "
            f"| {rows[-1]['success_last_100']:.2f} | {rows[-1]['return']:.0f} "
            f"| {f'{sum(term) / len(term):.4f}' if term else '-'} "
            f"| {seconds / 60:.1f} min ({sum(steps) / seconds:.0f} steps/s) |"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    for name in sys.argv[1:]:
        print(table(name) + "\n")

"""The ``clipft`` reward model's LeRobot processors (``make_reward_pre_post_processors`` finds them here).

The model takes camera frames as LeRobot's datasets give them and applies clipft's own training
preprocessing (crop, bicubic resize, open_clip's normalisation) itself, so the pipelines only move
data: the batch to the model's device before, the rewards back to the CPU after. They carry no
statistics: the dataset's image statistics are not the model's normalisation.
"""

from __future__ import annotations

from typing import Any

from lerobot.processor import (
    DeviceProcessorStep,
    PolicyAction,
    PolicyProcessorPipeline,
    policy_action_to_transition,
    transition_to_policy_action,
)

from clipft.rewards.configuration_clipft import ClipftConfig


def make_clipft_pre_post_processors(
    config: ClipftConfig, dataset_stats: dict | None = None
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]], PolicyProcessorPipeline[PolicyAction, PolicyAction]
]:
    """(pre, post): the batch to ``config.device``; the (B,) rewards to the CPU. ``dataset_stats`` is unused."""
    return (
        PolicyProcessorPipeline(steps=[DeviceProcessorStep(device=config.device or "cpu")], name="clipft_preprocessor"),
        PolicyProcessorPipeline(
            steps=[DeviceProcessorStep(device="cpu")],
            name="clipft_postprocessor",
            to_transition=policy_action_to_transition,
            to_output=transition_to_policy_action,
        ),
    )

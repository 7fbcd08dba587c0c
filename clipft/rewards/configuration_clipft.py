"""The ``clipft`` reward type of LeRobot (``lerobot.rewards``): its configuration.

Importing this module registers ``ClipftConfig`` under the name ``clipft`` with LeRobot's
``RewardModelConfig`` registry (draccus choices); LeRobot's factory then finds the model in
``modeling_clipft`` (``ClipftRewardModel``) and the processors in ``processor_clipft``
(``make_clipft_pre_post_processors``), the names its third-party lookup derives from this module's.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.configs.rewards import RewardModelConfig

CLIPFT_REWARD_TYPE = "clipft"


@RewardModelConfig.register_subclass(CLIPFT_REWARD_TYPE)
@dataclass
class ClipftConfig(RewardModelConfig):
    """A clipft export as a LeRobot reward model: the reward of a frame is the paper's signal R1 - R2
    of the change from the frame before it, R_i = cos(h[t] - h[t-1], g_i), against the texts T1/T2.

    ``pretrained_path`` is a clipft export (``RUN/export``: open_clip_config.json and
    open_clip_model.safetensors, as ``clipft train`` writes it), a Hub repo holding one, or a folder
    that ``save_pretrained`` wrote.
    """

    task: str = ""
    """Whose T1/T2 to use: a task of the export's clipft.json, else of clipft's task table; empty with
    t1/t2, or for an export of one task."""
    t1: str = ""
    """The instruction T1 (the reward is positive while it is being done); with t2, overrides ``task``."""
    t2: str = ""
    """The opposite text T2."""
    image_key: str = "observation.image"
    """The batch's camera image: (B, 2, C, H, W), the frame before and the frame (delta indices [-1, 0])."""
    device: str | None = "cpu"
    """torch device of the model."""
    open_clip_config: dict = field(default_factory=dict)
    """The export's open_clip_config.json (architecture and preprocessing), filled when it is loaded."""
    image_crop: list[int] = field(default_factory=list)
    """[left, top, right, bottom] of the camera image the model was trained on ([]: all of it), from the
    export's clipft.json."""
    export_info: dict = field(default_factory=dict)
    """The export's clipft.json (tasks, held-out accuracy, initialisation), for the model card."""

    @property
    def observation_delta_indices(self) -> list[int]:
        """The frame before and the frame: the pair whose change is scored."""
        return [-1, 0]

    @property
    def action_delta_indices(self) -> None:
        return None

    @property
    def reward_delta_indices(self) -> None:
        return None

    def validate_features(self) -> None:
        if self.input_features and self.image_key not in self.input_features:
            raise ValueError(
                f"clipft reward: image_key {self.image_key!r} is not among the input features "
                f"({', '.join(self.input_features)})"
            )

"""clipft's fine-tuned model as a LeRobot reward model (``lerobot.rewards``), type ``clipft``.

``import clipft.rewards`` registers the type; then LeRobot's own factory builds it from a clipft
export (a local folder or a Hub repo)::

    import clipft.rewards  # noqa: F401  (registers the "clipft" reward type)
    from lerobot.rewards.factory import make_reward_model, make_reward_model_config

    cfg = make_reward_model_config("clipft", pretrained_path="outputs/demo/run/export", task="drawer-open")
    reward_model = make_reward_model(cfg)
    reward = reward_model.compute_reward(batch)   # (B,) R1 - R2 of each frame against the one before

``clipft`` itself does not import this package: it loads torch and lerobot, which ``clipft --help``
does not need.
"""

from clipft.rewards.configuration_clipft import CLIPFT_REWARD_TYPE, ClipftConfig
from clipft.rewards.modeling_clipft import ClipftRewardModel
from clipft.rewards.processor_clipft import make_clipft_pre_post_processors

__all__ = ["CLIPFT_REWARD_TYPE", "ClipftConfig", "ClipftRewardModel", "make_clipft_pre_post_processors"]

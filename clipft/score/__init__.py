"""A clipft model as a progress and reward model: score recorded episodes, videos and environments."""

from clipft.score.api import EpisodeScores, ProgressModel

__all__ = ["EpisodeScores", "ProgressModel"]

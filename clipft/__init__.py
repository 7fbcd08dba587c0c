"""clipft: CLIP feature-based randomized control of robots from images and text."""

__version__ = "0.1.0"

"""FAIL-Detect: runtime failure detection for generative imitation-learning policies."""

__version__ = "0.1.0"

"""Small statistics shared by the benchmark scripts (run as `python benchmarks/<name>.py`,
which puts this folder on sys.path): the pipeline's own, re-exported."""

from pipeline.evaluation.metrics import wilson

__all__ = ["wilson"]

"""Ordered, interruptible parallel maps: spawned process workers and the optional Ray backend.

May import: `pipeline.core`."""

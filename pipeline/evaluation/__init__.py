"""Scoring detectors against outcomes: the evaluation table and per-rollout decisions
(`table`, methods and fusions through one loop), the metrics, the stratified bootstrap, and
the calibration-size and online-recalibration studies. Pure functions.

May import: `pipeline.core`, `pipeline.calibration`, `pipeline.scores`."""

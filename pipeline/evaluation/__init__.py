"""Scoring detectors against outcomes: the evaluation loop and per-rollout decisions
(`table`; methods and fusions, `fusion`, through one loop), the metrics, the stratified
bootstrap, and the calibration-size and online-recalibration studies, all pure functions;
and `outputs`, the one writer of what the evaluating stages write.

May import: `pipeline.core`, `pipeline.stores`, `pipeline.calibration`, `pipeline.scores`,
`pipeline.detector` (the exported detector)."""

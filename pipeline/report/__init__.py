"""The report: evaluation tables -> bootstrap CIs and significance tables, deterministic
matplotlib figures, metrics.json and a self-contained HTML page. Methods are ordered and
marked by their declared family and control attributes.

May import: `pipeline.core`, `pipeline.stores` (the regimes), `pipeline.calibration`,
`pipeline.evaluation`, `pipeline.scores`, `pipeline.sim` (the figure camera)."""

"""From success scores to thresholds: the calibration roles (`splits`), the one-sided
functional conformal band and the constant threshold (`conformal`), and the rules that fuse
two detectors (`fusion`). Pure functions.

May import: `pipeline.core`, `pipeline.stores` (the splits' table schema)."""

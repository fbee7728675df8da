"""The runtime detector a user puts in a control loop: one method's `FailureDetector`
(`single`), two methods fused (`fused`), and what an export records of its policy and
calibration (`export`). `load_detector(dir)` opens either kind.

May import: `pipeline.core`, `pipeline.stores` (the regimes), `pipeline.calibration`, `pipeline.scores`,
`pipeline.policy`."""

from pipeline.detector.fused import FusedDetector, load_detector
from pipeline.detector.single import Decision, FailureDetector

__all__ = ["Decision", "FailureDetector", "FusedDetector", "load_detector"]

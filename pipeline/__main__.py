"""`python -m pipeline`: runs the CLI under a fixed PYTHONHASHSEED.

Python randomizes str hashes per process, and one result was found to depend on it: NatPN's
trained model from `train-score` differed under PYTHONHASHSEED=5 from seeds 0-4 (same code,
data and params; the cause inside the training path is not yet found). Re-executing once with
the hash seed pinned makes every stage, and the workers it spawns, deterministic given the
params' seed. Set PYTHONHASHSEED yourself to choose another value."""

import os
import sys

if "PYTHONHASHSEED" not in os.environ:
    os.environ["PYTHONHASHSEED"] = "0"
    os.execv(sys.executable, [sys.executable, "-m", "pipeline", *sys.argv[1:]])

from pipeline.cli import main  # noqa: E402

main()

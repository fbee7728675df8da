"""The pins make a chain's bytes independent of what the CPU dispatchers would pick.

A tiny chain (3 lift demos, 20 training steps, 6 rendered rollouts, logpZO, split, evaluate) runs
twice through `python -m pipeline`: once as a user runs it, and once in an environment that sets
every library's dispatcher below the pinned level at once (oneDNN SSE4.1, ATen default, MKL
SSE4.2, OpenBLAS Nehalem, numpy without AVX/AVX2/FMA, llvmpipe SSE4.1, one thread): what an
older or different CPU would choose. With the pins (pipeline/core/portable.py) every output is
byte-identical. This machine cannot emulate a CPU *above* the pinned level (AVX-512), only the
dispatchers' choice below it; glibc's libm variants are not limited here because they follow
the CPU's FMA, which the pinned level requires (a CPU without it is refused).

The control, `FAIL_DETECT_CONTROL=1 pytest tests/core/test_portable_bytes.py`, runs both sides with
FAIL_DETECT_UNPINNED=1 and asserts that outputs then differ (the test detects the problem);
docs/DESIGN.md lists which ones did.
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
import zarr

from pipeline.core import kernel_probes, portable
from pipeline.core.profiles import profile_params
from tests.conftest import ROOT, run_env

pytestmark = pytest.mark.slow

CHAIN = [
    ["collect-demos", "--task", "lift"],
    ["train-policy", "--task", "lift", "--policy", "flow"],
    ["rollouts", "--task", "lift", "--policy", "flow", "--condition", "id"],
    ["embed-demos", "--task", "lift", "--policy", "flow"],
    ["train-score", "--task", "lift", "--policy", "flow", "--method", "logpZO"],
    ["score", "--task", "lift", "--policy", "flow", "--method", "logpZO"],
    ["split", "--task", "lift", "--policy", "flow"],
    ["evaluate", "--task", "lift", "--policy", "flow", "--method", "logpZO"],
]
# every dispatcher below the pinned level at once; not glibc (see the docstring)
LIMITED = {k: v for name, limit in kernel_probes.LIMITS.items() if name != "glibc" for k, v in limit.items()}
TIMINGS = "reports/timings"  # wall-clock facts: the only outputs allowed to differ


def tiny_params() -> dict:
    p = profile_params("smoke", ROOT)
    p.update(conditions=["id"], methods=["logpZO"], fusions=[])
    p["demos"].update(n=3, workers=1)
    p["sim"]["image_size"] = 32
    p["policy"]["crop"] = 32
    p["policy"]["train"].update(max_steps=20, warmup_steps=5, batch_size=16)
    p["rollouts"].update(n={"id": 6}, workers=1, max_steps={"lift": 24}, monitor_n={"id": 0})
    p["calibration"].update(n_pool=4, split_seeds=[0], small_width_set="undefined")
    p["scores"]["logpZO"]["epochs"] = 1
    return p


def run_chain(root: Path, extra: dict[str, str]) -> dict[str, str]:
    """Run CHAIN in `root` under `extra` (on top of an environment without any pin) and return
    the md5 of every output file but the timings."""
    root.mkdir(parents=True)
    (root / "params.yaml").write_text(yaml.safe_dump(tiny_params(), sort_keys=False))
    env = kernel_probes.probe_env({**extra, "PYTHONPATH": str(ROOT)}, pinned=False, base=run_env())
    for args in CHAIN:
        r = subprocess.run([sys.executable, "-m", "pipeline", *args], cwd=root, env=env, capture_output=True, text=True)
        assert r.returncode == 0, f"{args[0]}: {r.stdout[-2000:]}{r.stderr[-2000:]}"
    return {
        str(f.relative_to(root)): hashlib.md5(f.read_bytes()).hexdigest()
        for top in ("data", "models", "reports")
        for f in sorted((root / top).rglob("*"))
        if f.is_file() and not str(f.relative_to(root)).startswith(TIMINGS)
    }


def test_pinned_chain_gives_the_same_bytes_under_lower_dispatchers(tmp_path):
    control = os.environ.get("FAIL_DETECT_CONTROL") == "1"
    opt = {portable.OPT_OUT: "1"} if control else {}
    native = run_chain(tmp_path / "native", opt)
    level = "unpinned" if control else portable.LEVEL  # what the outputs say computed them
    assert zarr.open_group(str(tmp_path / "native/data/demos/lift.zarr"), mode="r").attrs["cpu_level"]["level"] == level
    summary = json.loads((tmp_path / "native/models/policy/s0/lift-flow/summary.json").read_text())
    assert summary["cpu_level"]["level"] == level
    limited = run_chain(tmp_path / "limited", {**opt, **LIMITED})
    assert native.keys() == limited.keys()
    differ = sorted(k for k in native if native[k] != limited[k])
    if control:
        print("differ without the pins:", differ)
        assert differ, "without the pins the outputs should differ; the test would not detect the problem"
    else:
        assert not differ, f"{len(differ)} of {len(native)} outputs differ under lower dispatchers: {differ[:12]}"
        assert any(k.startswith("models/policy") for k in native) and any(k.startswith("reports/eval") for k in native)

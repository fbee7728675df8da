"""NatPN's trained model is the same bytes in separate processes, whatever the hash seed.

A train-score of NatPN once gave another model under PYTHONHASHSEED=5 than under 0-4, and a
fresh clone's Push-T run once gave NatPN another balanced accuracy than the README's. Here NatPN
is fitted on the same data in two fresh processes (hash seeds 0 and 5, two torch threads, the
pins of `python -m pipeline`), and its saved files and scores are compared byte for byte."""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys

from pipeline.core import portable
from tests.conftest import ROOT, method_hparams, run_env

FIT = """
import hashlib, json, sys
import numpy as np, torch
from pathlib import Path
from pipeline.scores import make_method
torch.set_num_threads(2)
rng = np.random.default_rng(0)
o = (rng.normal(size=(800, 24)) @ rng.normal(size=(24, 24))).astype(np.float32)
a = rng.uniform(-1, 1, size=(800, 16, 7)).astype(np.float32)
m = make_method("NatPN", seed=0, **json.loads(sys.argv[1])).fit(o, a)
m.save(Path(sys.argv[2]))
print(hashlib.md5(m.score(o[:200], a[:200]).tobytes()).hexdigest())
"""


def _fit(tmp_path, hash_seed: int) -> tuple[str, dict[str, str]]:
    hp = method_hparams("NatPN", epochs=2, clusters=16)
    out = tmp_path / f"natpn-{hash_seed}"
    env = {**run_env(), **portable.PINS, "PYTHONHASHSEED": str(hash_seed)}
    r = subprocess.run(
        [sys.executable, "-c", FIT, json.dumps(hp), str(out)], cwd=ROOT, env=env, capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr[-2000:]
    files = {f.name: hashlib.md5(f.read_bytes()).hexdigest() for f in sorted(out.iterdir())}
    return r.stdout.strip(), files


def test_natpn_is_the_same_bytes_in_two_processes_with_other_hash_seeds(tmp_path):
    scores0, files0 = _fit(tmp_path, 0)
    scores5, files5 = _fit(tmp_path, 5)
    assert files0 and files0 == files5
    assert scores0 == scores5

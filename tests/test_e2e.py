"""The tiny end-to-end run: `dvc repro` on params-smoke.yaml in a temporary copy."""

import json
import shutil
import subprocess

import pytest
import yaml

from tests.conftest import run_env


@pytest.mark.slow
def test_dvc_repro_smoke(project):
    shutil.copy(project / "params-smoke.yaml", project / "params.yaml")
    env = run_env()
    r = subprocess.run(["dvc", "repro"], cwd=project, env=env, capture_output=True, text=True, timeout=1200)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    status = subprocess.run(["dvc", "status", "--json"], cwd=project, env=env, capture_output=True, text=True)
    assert json.loads(status.stdout or "{}") == {}
    params = yaml.safe_load((project / "params.yaml").read_text())
    for task in params["tasks"]:
        assert (project / f"data/demos/{task}.zarr/meta/episode_ends").exists()

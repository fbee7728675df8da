"""The tiny end-to-end run: `dvc repro` on params-smoke.yaml in a temporary copy, then the
invalidation rules: alpha re-runs only evaluate and report; one method's hyperparameters
re-run only that method's stages."""

import json
import shutil
import subprocess

import pytest
import yaml

from tests.conftest import run_env


def dvc(project, *args, timeout=1500):
    r = subprocess.run(["dvc", *args], cwd=project, env=run_env(), capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    return r.stdout


def stale(project) -> set[str]:
    return set(json.loads(dvc(project, "status", "--json") or "{}"))


@pytest.mark.slow
def test_dvc_repro_smoke_and_invalidation(project):
    shutil.copy(project / "params-smoke.yaml", project / "params.yaml")
    dvc(project, "repro")
    assert stale(project) == set()
    p = yaml.safe_load((project / "params.yaml").read_text())
    for task in p["tasks"]:
        assert (project / f"data/demos/{task}.zarr/meta/episode_ends").exists()
        for pol in p["policies"]:
            assert (project / f"models/policy/{task}-{pol}/model.pt").exists()
            for cond in p["conditions"]:
                assert (project / f"data/rollouts/{task}-{pol}-{cond}.zarr/episodes.parquet").exists()
            for m in p["methods"]:
                assert (project / f"reports/eval/{task}-{pol}-{m}.parquet").exists()
    metrics = json.loads((project / "reports/metrics.json").read_text())
    assert set(metrics[p["tasks"][0]][p["policies"][0]]["id"]) == set(p["methods"])
    assert (project / "reports/index.html").exists()

    original = (project / "params.yaml").read_text()
    p["conformal"]["alpha"] = 0.5
    (project / "params.yaml").write_text(yaml.safe_dump(p))
    changed = stale(project)
    assert changed and all(s.startswith("evaluate@") or s == "report" for s in changed), changed

    p = yaml.safe_load(original)
    p["scores"]["RND"]["epochs"] = 3
    (project / "params.yaml").write_text(yaml.safe_dump(p))
    changed = stale(project)
    assert changed and all(s.endswith("-RND") or s == "report" for s in changed), changed
    assert any(s.startswith("train-score@") for s in changed)

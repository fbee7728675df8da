import subprocess
import sys

import pytest

from tests.conftest import ROOT, run_env


def cli(*args, cwd=ROOT):
    return subprocess.run(
        [sys.executable, "-m", "pipeline", *args], cwd=cwd, capture_output=True, text=True, env=run_env()
    )


def test_help_lists_stages():
    r = cli("--help")
    assert r.returncode == 0
    assert "collect-demos" in r.stdout


@pytest.mark.parametrize(
    "args, message",
    [
        (["collect-demos", "--task", "stack"], "unknown task 'stack'"),
        (["collect-demos", "--task", "lift", "--params", "missing.yaml"], "params file not found"),
    ],
)
def test_clear_errors(args, message):
    r = cli(*args)
    assert r.returncode == 2
    assert message in r.stderr
    assert "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_bad_yaml_and_bad_values(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("sim: [unclosed\n")
    r = cli("collect-demos", "--task", "lift", "--params", str(bad))
    assert r.returncode == 2 and "not valid YAML" in r.stderr
    worse = tmp_path / "worse.yaml"
    sim = (
        "sim: {image_size: 84, max_steps: {lift: 100}}\n"
        "rollouts: {backend: processes}\nray: {address: '', num_gpus_per_worker: 0}\n"
    )
    rest = "noise: {lift: 0.07}, max_attempts_factor: 2.0, source: scripted, robomimic: {}, replay_tolerance: 0.05"
    demos = "n: 3, workers: 1, " + rest
    worse.write_text(sim + "demos: {n: 0, workers: 1, " + rest + "}\n")
    r = cli("collect-demos", "--task", "lift", "--params", str(worse))
    assert r.returncode == 2 and "demos.n" in r.stderr and "Traceback" not in r.stderr
    typo = tmp_path / "typo.yaml"
    typo.write_text(sim + "demos: {" + demos + ", nn: 3}\n")
    r = cli("collect-demos", "--task", "lift", "--params", str(typo))
    assert (
        r.returncode == 2
        and "params demos: unknown key 'nn' (allowed: n, seed, workers, noise, max_attempts_factor, source, robomimic, "
        "replay_tolerance)"
        in r.stderr
    )
    for detail in (0, 1.5):  # sim.mesh_detail: a share of faces, (0, 1]
        mesh = tmp_path / f"mesh{detail}.yaml"
        with_detail = sim.replace("image_size: 84", f"image_size: 84, mesh_detail: {detail}")
        mesh.write_text(with_detail + "demos: {" + demos + "}\n")
        r = cli("collect-demos", "--task", "lift", "--params", str(mesh))
        assert r.returncode == 2 and "sim.mesh_detail" in r.stderr and "Traceback" not in r.stderr, r.stderr
    missing = tmp_path / "missing.yaml"
    missing.write_text(sim + "demos: {n: 3, workers: 1, noise: {lift: 0.07}}\n")
    r = cli("collect-demos", "--task", "lift", "--params", str(missing))
    assert r.returncode == 2 and "demos.max_attempts_factor: required key is missing" in r.stderr


def test_score_hparam_typo_exits_2_naming_the_key(tmp_path):
    """`scores.RND.hiden: 64` must not train with a default width: it is refused before any work."""
    import yaml

    p = yaml.safe_load((ROOT / "params.yaml").read_text())
    p["scores"]["RND"]["hiden"] = 64
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(p))
    r = cli(
        "train-score",
        "--task",
        "lift",
        "--policy",
        "flow",
        "--method",
        "RND",
        "--params",
        str(tmp_path / "params.yaml"),
        cwd=tmp_path,
    )
    assert r.returncode == 2, r.stderr
    allowed = "epochs, batch_size, lr, arch, hidden, embed_dim, unet"
    assert f"params scores.RND: unknown key 'hiden' (allowed: {allowed})" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and not (tmp_path / "models").exists()


def test_results_without_a_run_exits_2_naming_the_stage(tmp_path):
    from tests.conftest import cli_in_process

    r = cli_in_process(["results", "--claims", str(tmp_path / "claims.json")], tmp_path)
    assert r.returncode == 2 and "run `dvc repro` (its across-seeds stage writes it)" in r.stderr, r.stderr

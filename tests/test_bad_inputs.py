"""Bad params fail closed: each case runs the CLI (in this process; tests/test_cli.py runs the
real entry point) on the default profile with one value broken, and must exit 2 with one line
naming the key, before any output is touched (an existing output is byte-identical afterwards).
More cases (damaged stores, interrupts, concurrent writers) are listed in issue 15."""

import hashlib

import pytest
import torch
import yaml

from tests.conftest import ROOT, cli_in_process

STAGE = {
    "rollouts": ["rollouts", "--task", "can", "--policy", "flow", "--condition", "id"],
    "rollouts-ood": ["rollouts", "--task", "can", "--policy", "flow", "--condition", "ood"],
    "monitor": ["monitor", "--task", "can", "--policy", "flow", "--condition", "ood"],
    "split": ["split", "--task", "can", "--policy", "flow"],
    "evaluate": ["evaluate", "--task", "can", "--policy", "flow", "--method", "logpZO"],
    "train-score": ["train-score", "--task", "can", "--policy", "flow", "--method", "PCA_kmeans"],
    "train-score-ACE": ["train-score", "--task", "can", "--policy", "flow", "--method", "ACE"],
    "train-score-VFD": ["train-score", "--task", "can", "--policy", "flow", "--method", "VFD"],
    "collect-demos": ["collect-demos", "--task", "can"],
    "train-policy": ["train-policy", "--task", "can", "--policy", "diffusion"],
    "report": ["report"],
    "across-seeds": ["across-seeds"],
    "evaluate-seed-x": ["evaluate", "--task", "can", "--policy", "flow", "--method", "logpZO", "--seed", "x"],
    "evaluate-fusion": ["evaluate-fusion", "--task", "can", "--policy", "flow", "--fusion", "F"],
    "score-all": ["score-all"],
    "evaluate-all": ["evaluate-all"],
    "export-demos": ["export-demos", "--task", "can", "--format", "hdf", "out.hdf5"],
    "export-demos-txt": ["export-demos", "--task", "can", "out.txt"],
}


class _Missing:
    """A key deleted from the params (a stable repr keeps the test ids the same in every process)."""

    def __repr__(self) -> str:
        return "<missing>"


MISSING = _Missing()


def edit(p: dict, dotted: str, value) -> None:
    *parents, last = dotted.split(".")
    node = p
    for k in parents:
        node = node[k]
    if value is MISSING:
        del node[last]
    else:
        node[last] = value


CASES = [
    ("rollouts", "rollouts.n.id", -5, "rollouts.n.id"),
    ("monitor", "rollouts.monitor_n.ood", -3, "rollouts.monitor_n.ood"),
    ("rollouts", "rollouts.n.idd", 5, "unknown condition 'idd'"),
    ("rollouts", "rollouts.max_steps.cann", 250, "unknown task 'cann'"),
    ("rollouts", "rollouts.max_steps.can", -1, "rollouts.max_steps.can"),
    ("rollouts", "rollouts.success_coverage", 1.5, "rollouts.success_coverage"),
    ("rollouts", "rollouts.success_coverage", MISSING, "rollouts.success_coverage"),
    ("rollouts-ood", "rollouts.perturbations.ood.ofset", [0, 0, 0.1], "bad options for perturbation 'camera_bump'"),
    ("rollouts", "scores.STAC.units", "cm", "scores.STAC.units"),
    ("rollouts", "scores.ACE.cell_fraction", 0, "params scores.ACE.cell_fraction: must be a number in (0, 1]"),
    ("train-score-ACE", "scores.ACE.cell_fraction", "wide", "scores.ACE.cell_fraction"),
    ("train-score-VFD", "scores.VFD.path_points", 0, "scores.VFD.path_points"),
    (
        "evaluate-fusion",
        "fusions",
        [{"name": "F", "of": ["RND", "RND"], "rule": "and", "window": 1, "style": "flags"}],
        "of must be distinct",
    ),
    ("score-all", "methods", ["logpZO", "logpZOO"], "unknown method 'logpZOO'"),
    ("evaluate-all", "policies", ["flow", "flw"], "unknown policy 'flw'"),
    ("evaluate-all", "conformal.alpha", 1.5, "conformal.alpha"),
    ("score-all", "compute.device", "tpu", "compute.device"),
    ("split", "calibration.split_seeds", [0, 0], "split_seeds must be distinct"),
    ("split", "calibration.split_seeds", [], "calibration.split_seeds"),
    ("evaluate", "conformal.alpha", MISSING, "conformal.alpha: required key is missing"),
    ("evaluate", "report.main_modulation", "tfunc2", "report.main_modulation"),
    ("evaluate", "conformal.modulations", ["const"], "report.main_modulation 'tfunc' is not in conformal.modulations"),
    ("split", "calibration.pool_failures", "drop", "calibration.pool_failures"),
    ("split", "calibration.small_width_set", "ignore", "calibration.small_width_set"),
    ("split", "conformal.alpha", 1.5, "conformal.alpha must be in (0, 1), got 1.5"),
    ("evaluate", "conformal.transform", "log10", "conformal.transform"),
    ("evaluate", "conformal.smooth", 0, "conformal.smooth"),
    ("evaluate", "conformal.robust_quantile", 1.5, "conformal.robust_quantile"),
    ("train-score", "scores.PCA_kmeans.variance", 1.5, "scores.PCA_kmeans.variance"),
    ("train-score", "scores.PCA_kmeans.clusters", "abc", "scores.PCA_kmeans.clusters"),
    ("collect-demos", "demos.noise.cann", 0.1, "unknown task 'cann'"),
    ("collect-demos", "sedd", 0, "unknown top-level key 'sedd'"),
    ("collect-demos", "demos.source", "human", "demos.source"),
    ("collect-demos", "demos.replay_tolerance", 0, "demos.replay_tolerance"),
    ("collect-demos", "demos.seed", -1, "demos.seed"),
    ("collect-demos", "demos.seed", 10, "demos.seed"),
    ("collect-demos", "demos.n", 6000, "a demo draw (demos.seed) holds 10000 reset seeds"),
    ("collect-demos", "demos.robomimic", {"can": {"path": "data/robomimic/can.hdf5", "filter_key": 3}}, "filter_key"),
    ("collect-demos", "demos.source", "robomimic", "demos.robomimic has no entry for task 'can'"),
    ("collect-demos", "demos.source", {"square": "scripted"}, "demos.source has no entry for task 'can'"),
    ("collect-demos", "demos.source", {"cann": "scripted"}, "unknown task 'cann'"),
    ("train-policy", "policy.cameras", {"can": ["shouldercamera0"]}, "cameras.can must be distinct names from"),
    (
        "train-policy",
        "policy.cameras",
        {"square": ["agentview", "robot0_eye_in_hand"]},
        "policy.cameras has no entry for task 'can'",
    ),
    (
        "rollouts-ood",
        "rollouts.perturbations.ood.variant",
        "video",
        "camera_bump variant must be one of authors, paper",
    ),
    ("rollouts-ood", "rollouts.perturbations.ood.camera", "sideview", "task 'can' has no camera 'sideview'"),
    (
        "rollouts-ood",
        "rollouts.perturbations.ood",
        {"name": "block_shift", "mass_scale": 0.5},
        "perturbation 'block_shift' needs a pusht task; 'can' is robosuite",
    ),
    (
        "collect-demos",
        "demos.robomimic",
        {"can": {"path": "/data/can.hdf5", "filter_key": None}},
        "path must be a file under data/robomimic/",
    ),
    (
        "collect-demos",
        "demos.robomimic",
        {
            "can": {"path": "data/robomimic/none.hdf5", "filter_key": None},
            "cann": {"path": "data/robomimic/x.hdf5", "filter_key": None},
        },
        "unknown task 'cann'",
    ),
    ("train-policy", "policy.diffusion.prediction", "v", "policy.diffusion.prediction"),
    ("train-policy", "policy.diffusion.clip_sample", "maybe", "policy.diffusion.clip_sample"),
    ("train-policy", "policy.diffusion.train", {"epoch": 40}, "params policy.diffusion.train: unknown key 'epoch'"),
    (
        "train-policy",
        "policy.diffusion.train",
        {"lr": -1.0},
        "policy.diffusion.train.lr: Input should be greater than 0",
    ),
    ("train-policy", "policy.flow.train", {"epochs": 0}, "policy.flow.train.epochs"),
    ("train-policy", "compute.device", "tpu", "compute.device"),
    ("rollouts", "compute.device", "gpu", "compute.device must be one of auto, cpu, cuda"),
    ("rollouts", "rollouts.backend", "dask", "rollouts.backend"),
    ("collect-demos", "rollouts.backend", "dask", "rollouts.backend must be one of processes, ray, got 'dask'"),
    ("collect-demos", "ray.num_gpus_per_worker", -1, "ray.num_gpus_per_worker"),
    ("rollouts", "ray.adress", "auto", "params ray: unknown key 'adress'"),
    ("report", "report.calibration_sizes", [10, 10], "calibration_sizes must be distinct"),
    ("report", "report.calibration_sizes", [0], "report.calibration_sizes"),
    ("report", "report.calibration_draws", 0, "report.calibration_draws"),
    ("report", "report.recalibration_bin", 0, "report.recalibration_bin"),
    ("report", "report.recalibration_max_width", 0, "report.recalibration_max_width"),
    ("monitor", "rollouts.monitor_recalibrate", True, "needs rollouts.stop_on_detection: false"),
    ("export-demos", "seeds", [0], "unknown format 'hdf'"),
    ("export-demos-txt", "seeds", [0], "the output must be an .hdf5 file"),
    ("across-seeds", "seeds", [], "params seeds must be a non-empty list of training seeds"),
    ("across-seeds", "seeds", 3, "params seeds must be a non-empty list of training seeds"),
    ("across-seeds", "seeds", [0, 1, 0], "training seed 0 is listed twice"),
    ("across-seeds", "seeds", [0, -1], "every training seed must be a non-negative integer, got -1"),
    ("report", "seeds", [0, 1.5], "every training seed must be a non-negative integer, got 1.5"),
    ("across-seeds", "report.main_modulation", "tfunc2", "unknown report.main_modulation 'tfunc2'"),
    ("evaluate-seed-x", "seeds", [0], "--seed must be a non-negative integer"),
    ("rollouts", "sim.mesh_detail", 0, "sim.mesh_detail"),
    ("collect-demos", "sim.mesh_detail", 1.5, "sim.mesh_detail"),
]
if not torch.cuda.is_available():  # on a GPU machine these are valid settings
    CASES += [
        ("train-policy", "compute.device", "cuda", "compute.device is cuda but torch"),
        ("rollouts", "compute.device", "cuda", "sees no GPU"),
    ]


def test_the_old_seed_key_names_its_replacement(tmp_path):
    p = yaml.safe_load((ROOT / "params.yaml").read_text())
    del p["seeds"]
    p["seed"] = 3
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(p))
    r = cli_in_process(STAGE["train-policy"], tmp_path)
    assert r.returncode == 2 and "`seed: 3` is now `seeds: [3]`" in r.stderr, r.stderr


@pytest.mark.parametrize("stage, key, value, message", CASES, ids=[f"{c[1]}={c[2]!r}" for c in CASES])
def test_bad_param_exits_2_naming_it_and_touches_nothing(tmp_path, stage, key, value, message):
    p = yaml.safe_load((ROOT / "params.yaml").read_text())
    edit(p, key, value)
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(p))
    existing = tmp_path / "data/rollouts/s0/can-flow-id.zarr/episodes.parquet"  # a stand-in earlier output
    existing.parent.mkdir(parents=True)
    existing.write_bytes(b"an earlier output")
    before = {f: hashlib.sha256(f.read_bytes()).hexdigest() for f in tmp_path.rglob("*") if f.is_file()}
    r = cli_in_process(STAGE[stage], tmp_path)
    assert r.returncode == 2, r.stderr[-2000:]
    assert message in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr
    after = {f: hashlib.sha256(f.read_bytes()).hexdigest() for f in tmp_path.rglob("*") if f.is_file()}
    assert after == before

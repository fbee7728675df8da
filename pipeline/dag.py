"""The stage table: one entry per pipeline step, saying what it fans out over, which params
keys it reads, which artifacts it reads and writes, and which module runs it.

The Typer commands are generated from this table (pipeline/cli.py). dvc.yaml stays
hand-written and readable; tests/test_dvc_yaml.py checks it against the table (params keys,
outs, metrics, data deps) and checks that its code deps cover every file each stage imports.
Paths come from pipeline/core/paths.py, so the table, the stages and the tests agree by
construction. Nothing here imports a heavy library: the CLI's `--help` stays instant.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from pipeline.core import paths
from pipeline.core.declared import recorded_params_keys

PathFn = Callable[..., object]
# the params of the per-call statistics the score methods declare (ScoreMethod.records): the
# rollouts compute them, so these keys re-run the rollouts, and no other key of scores.* does
RECORDED = tuple(recorded_params_keys())


@dataclass(frozen=True)
class StageSpec:
    name: str  # the CLI command and the dvc.yaml stage
    module: str  # pipeline.stages.<module>.run(<axes>, params=...) runs it
    axes: tuple[str, ...]  # fan-out; the CLI takes one --<axis> option per entry (`seed`: the training seed)
    params: tuple[str, ...]  # declared params keys, dotted; `{method}`, `{condition}`: that axis's value
    help: str
    inputs: tuple[PathFn, ...] = ()  # artifacts read (each a function of the axes it names)
    outputs: tuple[PathFn, ...] = ()  # cached DVC outs
    metrics: tuple[PathFn, ...] = ()  # metrics files (cached, so a remote shares them too)
    plots: tuple[PathFn, ...] = ()  # plot data (cached)
    dvc: bool = True  # False: a command only (monitor), not a DVC stage

    def params_for(self, **axes: str) -> list[str]:
        """The declared keys with each given axis placeholder filled in (`method="RND"`)."""
        keys = list(self.params)
        for axis, value in axes.items():
            keys = [k.replace(f"{{{axis}}}", value) for k in keys]
        return keys

    def make_output_folders(self) -> None:
        """Create the folders among the stage's outputs (the training seed's, from the environment)
        that no computation wrote to, such as a profile without fusions' detectors: DVC caches
        each out and fails on a missing one."""
        for fn in self.outputs:
            for folder in resolve(fn):
                folder.mkdir(parents=True, exist_ok=True)


def _rollouts_all(task, policy, seed=None, **_):
    """The stages that read every condition's rollouts (`conditions` is a list, which a DVC
    matrix cannot expand into deps) depend on the whole rollouts folder: DVC then orders them
    after every rollouts stage and re-runs them when any condition's rollouts change (an extra
    condition such as `object` included). The folder is the training seed's, so a new seed's
    rollouts re-run nothing of the other seeds; the price: another task's or policy's new
    rollouts of the same seed re-run them too."""
    return (paths.rollouts(task, policy, "id", seed=seed).parent,)


def _seed_folder(artifact: paths.Artifact) -> PathFn:
    """The training seed's whole folder of `artifact` (every task's, policy's and method's files
    of that seed). A stage that reads or writes every method's files (the seed's evaluation: any
    number of methods and fusions) names folders, which DVC hashes and restores whole, since a
    matrix cannot list a params list's entries as deps or outs. The price: another task's,
    policy's or method's new files of the same seed re-run that stage (it takes a minute)."""

    def folder(seed=None, **_) -> tuple:
        return (artifact(**{axis: "_" for axis in artifact.axes}, seed=seed).parent,)

    return folder


def _folders(*folders: str) -> tuple[paths.Artifact, ...]:
    """Whole artifact folders (every training seed's files in them) as one stage's inputs."""
    return tuple(paths.Artifact(*folder.rsplit("/", 1)) for folder in folders)


STAGES: tuple[StageSpec, ...] = (
    StageSpec(
        "collect-demos",
        "collect_demos",
        ("task",),
        ("sim", "demos", "rollouts.backend", "ray"),
        "Scripted-expert demos, or robomimic HDF5 demos replayed (demos.source) -> data/demos/<task>.zarr.",
        inputs=(paths.robomimic_files,),
        outputs=(paths.demos,),
    ),
    StageSpec(
        "train-policy",
        "train_policy",
        ("task", "policy", "seed"),
        ("compute", "policy"),
        "Train a flow or diffusion policy on the demos -> models/policy/s<seed>/<task>-<policy>/.",
        inputs=(paths.demos, paths.external_files),
        outputs=(paths.policy,),
        metrics=(paths.train_timing,),
        plots=(paths.train_curve,),
    ),
    StageSpec(
        "rollouts",
        "rollouts",
        ("task", "policy", "condition", "seed"),
        # key level: the monitor's keys (rollouts.monitor, stop_on_detection, monitor_n) never re-run
        # rollouts, and one condition's count (rollouts.n.<condition>) re-runs that condition only
        (
            "sim",
            "compute.device",
            "rollouts.n.{condition}",
            "rollouts.workers",
            "rollouts.backend",
            "ray",
            "rollouts.stop_on_success",
            "rollouts.stac_samples",
            "rollouts.frames_for",
            "rollouts.checkpoint_every",
            "rollouts.perturbations",
            "rollouts.max_steps",
            "rollouts.success_coverage",
            *RECORDED,
        ),
        "Closed-loop rollouts (id, or a shift such as ood) -> data/rollouts/s<seed>/<task>-<policy>-<condition>.zarr.",
        inputs=(paths.policy, paths.external_files),
        outputs=(paths.rollouts,),
    ),
    StageSpec(
        "monitor",
        "monitor",
        ("task", "policy", "condition", "seed"),
        (
            "sim",
            "compute.device",
            "rollouts",
            "ray",
            *RECORDED,
            "methods",
            "fusions",
        ),
        "Rollouts with the rollouts.monitor detector running online (a command, not a DVC stage) "
        "-> data/monitor/s<seed>/<task>-<policy>-<condition>.zarr.",
        dvc=False,
    ),
    StageSpec(
        "embed-demos",
        "embed_demos",
        ("task", "policy", "seed"),
        ("compute",),
        "Demo windows through the policy encoder -> data/features/s<seed>/<task>-<policy>.zarr.",
        inputs=(paths.demos, paths.policy, paths.external_files),
        outputs=(paths.features,),
    ),
    StageSpec(
        "train-score",
        "train_score",
        ("task", "policy", "method", "seed"),
        ("compute", "scores.{method}"),
        "Fit one score method on successful demo features -> models/scores/s<seed>/<task>-<policy>-<method>/.",
        inputs=(paths.features, paths.policy),
        outputs=(paths.score_model,),
    ),
    StageSpec(
        "score",
        "score",
        ("task", "policy", "method", "seed"),
        ("compute", "conditions"),
        "Score every rollout call of one method -> data/scores/s<seed>/<task>-<policy>-<method>.parquet "
        "(a command; DVC runs score-all).",
        dvc=False,
    ),
    StageSpec(
        "score-all",
        "score_all",
        ("seed",),
        ("tasks", "policies", "methods", "compute", "conditions"),
        "Every task-policy's score methods of one training seed, each as score computes it, in one process "
        "-> the seed's data/scores folder.",
        inputs=(_seed_folder(paths.score_model), _seed_folder(paths.rollouts)),
        outputs=(_seed_folder(paths.scores),),
    ),
    StageSpec(
        "split",
        "split",
        ("task", "policy", "seed"),
        ("conditions", "calibration", "conformal.alpha"),
        "Calibration roles per split seed -> data/splits/s<seed>/<task>-<policy>.parquet.",
        inputs=(_rollouts_all,),
        outputs=(paths.splits,),
    ),
    StageSpec(
        "evaluate",
        "evaluate",
        ("task", "policy", "method", "seed"),
        ("conformal", "calibration.split_seeds", "report.main_modulation"),
        "One method's conformal decisions and metrics -> reports/eval/s<seed>/<task>-<policy>-<method>.parquet, "
        "the bands, and the runtime detector models/detectors/s<seed>/<task>-<policy>-<method>/ (a command; "
        "DVC runs evaluate-all).",
        dvc=False,
    ),
    StageSpec(
        "evaluate-fusion",
        "evaluate_fusion",
        ("task", "policy", "fusion", "seed"),
        ("conformal", "calibration.split_seeds", "report.main_modulation", "methods", "fusions"),
        "One fusion of methods (params fusions) -> its eval table, bands, decisions, fused scores "
        "reports/fused/s<seed>/<task>-<policy>-<fusion>.parquet and detector (a command; DVC runs evaluate-all).",
        dvc=False,
    ),
    StageSpec(
        "evaluate-all",
        "evaluate_all",
        ("seed",),
        ("tasks", "policies", "methods", "fusions", "conformal", "calibration.split_seeds", "report.main_modulation"),
        "Every task-policy's methods and fusions of one training seed, each as evaluate and evaluate-fusion "
        "compute it, in one process -> the seed's reports/eval, reports/bands, reports/decisions, reports/fused "
        "and models/detectors folders.",
        inputs=tuple(_seed_folder(a) for a in (paths.scores, paths.splits, paths.score_model, paths.policy)),
        outputs=tuple(
            _seed_folder(a)
            for a in (paths.evaluation, paths.bands, paths.decisions, paths.fused_scores, paths.detector)
        ),
    ),
    StageSpec(
        "across-seeds",
        "across_seeds",
        (),
        (
            "seeds",
            "tasks",
            "policies",
            "conditions",
            "methods",
            "fusions",
            "conformal",
            "report.main_modulation",
            "claims",
        ),
        "Every task-policy's results across the training seeds and the paper's claims decided on them "
        "-> reports/claims.json.",
        # every seed's folder: the stage reads the files params name inside them (never a glob)
        inputs=_folders("reports/eval", "reports/decisions", "reports/fused", "data/scores"),
        outputs=(paths.claims,),
    ),
    StageSpec(
        "report",
        "report",
        (),
        ("seeds", "tasks", "policies", "conditions", "methods", "fusions", "calibration", "conformal", "report"),
        "Figures, tables and HTML -> reports/index.html, reports/figures/, reports/metrics.json.",
        # the report reads the files params name inside these folders (never a glob)
        inputs=_folders(
            "reports/eval",
            "reports/bands",
            "reports/decisions",
            "reports/fused",
            "data/scores",
            "data/splits",
            "data/rollouts",
        )
        + (paths.claims,),
        outputs=tuple(paths.Artifact("reports", name) for name in ("index.html", "figures", "pdf")),
        metrics=(paths.metrics,),
        plots=tuple(
            paths.Artifact("reports/plots", f"{name}.csv") for name in ("metrics", "alpha_ablation", "success_rate")
        ),
    ),
)
BY_NAME = {s.name: s for s in STAGES}


def spec(name: str) -> StageSpec:
    return BY_NAME[name]


def resolve(fn: PathFn, **axes: str) -> list[object]:
    """Call a table path function with the axes it names; tuples (several paths) are flattened."""
    if isinstance(fn, paths.Artifact):
        seed = {"seed": axes["seed"]} if fn.per_seed and "seed" in axes else {}
        return [fn(**{k: v for k, v in axes.items() if k in fn.axes}, **seed)]
    out = fn(**axes)
    return list(out) if isinstance(out, tuple) else [out]

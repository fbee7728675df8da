# FAIL-Detect pipeline. Fan-out lists come from params.yaml (tasks, policies, conditions, methods).
# tests/test_dvc_yaml.py checks every stage against the stage table in pipeline/dag.py: the params
# keys it reads, its outs, and its code deps, which are exactly the project files (or whole
# subpackages) the stage imports, written by `python -m tools.dvc_deps` after the data deps.
stages:
  collect-demos:
    foreach: ${tasks}
    do:
      cmd: python -m pipeline collect-demos --task ${item}
      deps:
        - data/robomimic
        - pipeline/__init__.py
        - pipeline/__main__.py
        - pipeline/core/__init__.py
        - pipeline/core/config.py
        - pipeline/core/declared.py
        - pipeline/core/device.py
        - pipeline/core/errors.py
        - pipeline/core/io.py
        - pipeline/core/params.py
        - pipeline/core/paths.py
        - pipeline/core/portable.py
        - pipeline/core/progress.py
        - pipeline/core/seeds.py
        - pipeline/core/task_config.py
        - pipeline/dag.py
        - pipeline/parallel
        - pipeline/sim/__init__.py
        - pipeline/sim/env.py
        - pipeline/sim/env_base.py
        - pipeline/sim/expert_base.py
        - pipeline/sim/expert_pool.py
        - pipeline/sim/experts.py
        - pipeline/sim/fast_control.py
        - pipeline/sim/light_meshes.py
        - pipeline/sim/pusht_env.py
        - pipeline/sim/pusht_expert.py
        - pipeline/sim/replay.py
        - pipeline/sim/tasks.py
        - pipeline/sim/transport_expert.py
        - pipeline/sources/__init__.py
        - pipeline/sources/robomimic.py
        - pipeline/stages/__init__.py
        - pipeline/stages/collect_demos.py
        - pipeline/stores/__init__.py
        - pipeline/stores/checkpoints.py
        - pipeline/stores/episodes.py
        - pipeline/stores/schema.py
      params:
        - sim
        - demos
        - rollouts.backend
        - ray
      outs:
        - data/demos/${item}.zarr

  train-policy:
    matrix:
      task: ${tasks}
      policy: ${policies}
      seed: ${seeds}
    cmd: python -m pipeline train-policy --task ${item.task} --policy ${item.policy} --seed ${item.seed}
    deps:
      - data/demos/${item.task}.zarr
      - data/external
      - pipeline/__init__.py
      - pipeline/__main__.py
      - pipeline/chunks/__init__.py
      - pipeline/chunks/entropy.py
      - pipeline/core/__init__.py
      - pipeline/core/action_scale.py
      - pipeline/core/config.py
      - pipeline/core/declared.py
      - pipeline/core/device.py
      - pipeline/core/errors.py
      - pipeline/core/io.py
      - pipeline/core/params.py
      - pipeline/core/paths.py
      - pipeline/core/portable.py
      - pipeline/core/progress.py
      - pipeline/core/seeds.py
      - pipeline/core/task_config.py
      - pipeline/dag.py
      - pipeline/policy
      - pipeline/sim/__init__.py
      - pipeline/sim/tasks.py
      - pipeline/sources/__init__.py
      - pipeline/sources/external.py
      - pipeline/stages/__init__.py
      - pipeline/stages/train_policy.py
      - pipeline/stores/__init__.py
      - pipeline/stores/episodes.py
      - pipeline/stores/schema.py
    params:
      - compute
      - policy
    outs:
      - models/policy/s${item.seed}/${item.task}-${item.policy}
    metrics:
      - reports/timings/s${item.seed}/train-policy-${item.task}-${item.policy}.json
    plots:
      - reports/train/s${item.seed}/${item.task}-${item.policy}.csv:
          x: step
          y: loss

  rollouts:
    matrix:
      task: ${tasks}
      policy: ${policies}
      condition: ${conditions}
      seed: ${seeds}
    cmd: python -m pipeline rollouts --task ${item.task} --policy ${item.policy} --condition ${item.condition} --seed ${item.seed}
    deps:
      - models/policy/s${item.seed}/${item.task}-${item.policy}
      - data/external
      - pipeline/__init__.py
      - pipeline/__main__.py
      - pipeline/chunks
      - pipeline/core/__init__.py
      - pipeline/core/action_scale.py
      - pipeline/core/config.py
      - pipeline/core/declared.py
      - pipeline/core/device.py
      - pipeline/core/errors.py
      - pipeline/core/io.py
      - pipeline/core/params.py
      - pipeline/core/paths.py
      - pipeline/core/portable.py
      - pipeline/core/progress.py
      - pipeline/core/seeds.py
      - pipeline/core/task_config.py
      - pipeline/dag.py
      - pipeline/parallel
      - pipeline/policy/__init__.py
      - pipeline/policy/encoder.py
      - pipeline/policy/heads.py
      - pipeline/policy/model.py
      - pipeline/policy/normalizer.py
      - pipeline/policy/unet.py
      - pipeline/rollout/__init__.py
      - pipeline/rollout/collection.py
      - pipeline/rollout/episode.py
      - pipeline/rollout/recorded.py
      - pipeline/sim/__init__.py
      - pipeline/sim/env.py
      - pipeline/sim/env_base.py
      - pipeline/sim/fast_control.py
      - pipeline/sim/light_meshes.py
      - pipeline/sim/perturbations.py
      - pipeline/sim/pusht_env.py
      - pipeline/sim/tasks.py
      - pipeline/sources/__init__.py
      - pipeline/sources/external.py
      - pipeline/sources/external_rollouts.py
      - pipeline/stages/__init__.py
      - pipeline/stages/rollouts.py
      - pipeline/stores/__init__.py
      - pipeline/stores/checkpoints.py
      - pipeline/stores/episodes.py
      - pipeline/stores/schema.py
    params:
      - sim
      - compute.device
      - rollouts.n.${item.condition}
      - rollouts.workers
      - rollouts.backend
      - ray
      - rollouts.stop_on_success
      - rollouts.stac_samples
      - rollouts.frames_for
      - rollouts.checkpoint_every
      - rollouts.perturbations
      - rollouts.max_steps
      - rollouts.success_coverage
      - scores.ACE.cell_fraction
      - scores.STAC.units
    outs:
      - data/rollouts/s${item.seed}/${item.task}-${item.policy}-${item.condition}.zarr

  embed-demos:
    matrix:
      task: ${tasks}
      policy: ${policies}
      seed: ${seeds}
    cmd: python -m pipeline embed-demos --task ${item.task} --policy ${item.policy} --seed ${item.seed}
    deps:
      - data/demos/${item.task}.zarr
      - models/policy/s${item.seed}/${item.task}-${item.policy}
      - data/external
      - pipeline/__init__.py
      - pipeline/__main__.py
      - pipeline/chunks/__init__.py
      - pipeline/chunks/entropy.py
      - pipeline/core/__init__.py
      - pipeline/core/action_scale.py
      - pipeline/core/config.py
      - pipeline/core/declared.py
      - pipeline/core/device.py
      - pipeline/core/errors.py
      - pipeline/core/io.py
      - pipeline/core/params.py
      - pipeline/core/paths.py
      - pipeline/core/portable.py
      - pipeline/core/progress.py
      - pipeline/core/seeds.py
      - pipeline/core/task_config.py
      - pipeline/dag.py
      - pipeline/policy/__init__.py
      - pipeline/policy/dataset.py
      - pipeline/policy/encoder.py
      - pipeline/policy/heads.py
      - pipeline/policy/model.py
      - pipeline/policy/normalizer.py
      - pipeline/policy/unet.py
      - pipeline/sim/__init__.py
      - pipeline/sim/tasks.py
      - pipeline/sources/__init__.py
      - pipeline/sources/external.py
      - pipeline/stages/__init__.py
      - pipeline/stages/embed_demos.py
      - pipeline/stores/__init__.py
      - pipeline/stores/episodes.py
      - pipeline/stores/schema.py
    params:
      - compute
    outs:
      - data/features/s${item.seed}/${item.task}-${item.policy}.zarr

  train-score:
    matrix:
      task: ${tasks}
      policy: ${policies}
      method: ${methods}
      seed: ${seeds}
    cmd: python -m pipeline train-score --task ${item.task} --policy ${item.policy} --method ${item.method} --seed ${item.seed}
    deps:
      - models/policy/s${item.seed}/${item.task}-${item.policy}
      - data/features/s${item.seed}/${item.task}-${item.policy}.zarr
      - pipeline/__init__.py
      - pipeline/__main__.py
      - pipeline/chunks/__init__.py
      - pipeline/chunks/entropy.py
      - pipeline/chunks/mmd.py
      - pipeline/core/__init__.py
      - pipeline/core/action_scale.py
      - pipeline/core/config.py
      - pipeline/core/declared.py
      - pipeline/core/device.py
      - pipeline/core/errors.py
      - pipeline/core/io.py
      - pipeline/core/params.py
      - pipeline/core/paths.py
      - pipeline/core/portable.py
      - pipeline/core/progress.py
      - pipeline/dag.py
      - pipeline/policy/__init__.py
      - pipeline/policy/heads.py
      - pipeline/policy/unet.py
      - pipeline/scores/${item.method}.py
      - pipeline/scores/__init__.py
      - pipeline/scores/base.py
      - pipeline/scores/flows.py
      - pipeline/scores/unets.py
      - pipeline/sim/__init__.py
      - pipeline/sim/tasks.py
      - pipeline/stages/__init__.py
      - pipeline/stages/train_score.py
      - pipeline/stores/__init__.py
      - pipeline/stores/episodes.py
      - pipeline/stores/schema.py
    params:
      - compute
      - scores.${item.method}
    outs:
      - models/scores/s${item.seed}/${item.task}-${item.policy}-${item.method}

  score-all:
    matrix:
      seed: ${seeds}
    cmd: python -m pipeline score-all --seed ${item.seed}
    deps:
      - models/scores/s${item.seed}
      - data/rollouts/s${item.seed}
      - pipeline/__init__.py
      - pipeline/__main__.py
      - pipeline/chunks/__init__.py
      - pipeline/chunks/entropy.py
      - pipeline/chunks/mmd.py
      - pipeline/core/__init__.py
      - pipeline/core/action_scale.py
      - pipeline/core/config.py
      - pipeline/core/declared.py
      - pipeline/core/device.py
      - pipeline/core/errors.py
      - pipeline/core/io.py
      - pipeline/core/params.py
      - pipeline/core/paths.py
      - pipeline/core/portable.py
      - pipeline/core/progress.py
      - pipeline/dag.py
      - pipeline/evaluation/__init__.py
      - pipeline/evaluation/scoring.py
      - pipeline/policy/__init__.py
      - pipeline/policy/heads.py
      - pipeline/policy/unet.py
      - pipeline/scores
      - pipeline/sim/__init__.py
      - pipeline/sim/tasks.py
      - pipeline/stages/__init__.py
      - pipeline/stages/score_all.py
      - pipeline/stores/__init__.py
      - pipeline/stores/episodes.py
      - pipeline/stores/rollout_stores.py
      - pipeline/stores/schema.py
      - pipeline/stores/tables.py
    params:
      - tasks
      - policies
      - methods
      - compute
      - conditions
    outs:
      - data/scores/s${item.seed}

  split:
    matrix:
      task: ${tasks}
      policy: ${policies}
      seed: ${seeds}
    cmd: python -m pipeline split --task ${item.task} --policy ${item.policy} --seed ${item.seed}
    deps:
      - data/rollouts/s${item.seed}
      - pipeline/__init__.py
      - pipeline/__main__.py
      - pipeline/calibration/__init__.py
      - pipeline/calibration/conformal.py
      - pipeline/calibration/splits.py
      - pipeline/core/__init__.py
      - pipeline/core/config.py
      - pipeline/core/declared.py
      - pipeline/core/device.py
      - pipeline/core/errors.py
      - pipeline/core/io.py
      - pipeline/core/params.py
      - pipeline/core/paths.py
      - pipeline/core/portable.py
      - pipeline/core/progress.py
      - pipeline/dag.py
      - pipeline/policy/__init__.py
      - pipeline/sim/__init__.py
      - pipeline/sim/tasks.py
      - pipeline/stages/__init__.py
      - pipeline/stages/split.py
      - pipeline/stores/__init__.py
      - pipeline/stores/episodes.py
      - pipeline/stores/rollout_stores.py
      - pipeline/stores/schema.py
    params:
      - conditions
      - calibration
      - conformal.alpha
    outs:
      - data/splits/s${item.seed}/${item.task}-${item.policy}.parquet

  evaluate-all:
    matrix:
      seed: ${seeds}
    cmd: python -m pipeline evaluate-all --seed ${item.seed}
    deps:
      - data/scores/s${item.seed}
      - data/splits/s${item.seed}
      - models/scores/s${item.seed}
      - models/policy/s${item.seed}
      - pipeline/__init__.py
      - pipeline/__main__.py
      - pipeline/calibration/__init__.py
      - pipeline/calibration/combination.py
      - pipeline/calibration/conformal.py
      - pipeline/calibration/fusion.py
      - pipeline/chunks/__init__.py
      - pipeline/chunks/entropy.py
      - pipeline/chunks/mmd.py
      - pipeline/core/__init__.py
      - pipeline/core/action_scale.py
      - pipeline/core/config.py
      - pipeline/core/declared.py
      - pipeline/core/device.py
      - pipeline/core/errors.py
      - pipeline/core/io.py
      - pipeline/core/params.py
      - pipeline/core/paths.py
      - pipeline/core/portable.py
      - pipeline/core/progress.py
      - pipeline/core/seeds.py
      - pipeline/core/task_config.py
      - pipeline/dag.py
      - pipeline/detector
      - pipeline/evaluation/__init__.py
      - pipeline/evaluation/fusion.py
      - pipeline/evaluation/metrics.py
      - pipeline/evaluation/outputs.py
      - pipeline/evaluation/ranking.py
      - pipeline/evaluation/runs.py
      - pipeline/evaluation/table.py
      - pipeline/policy/__init__.py
      - pipeline/policy/encoder.py
      - pipeline/policy/heads.py
      - pipeline/policy/model.py
      - pipeline/policy/normalizer.py
      - pipeline/policy/unet.py
      - pipeline/scores
      - pipeline/sim/__init__.py
      - pipeline/sim/tasks.py
      - pipeline/stages/__init__.py
      - pipeline/stages/evaluate_all.py
      - pipeline/stores/__init__.py
      - pipeline/stores/schema.py
      - pipeline/stores/tables.py
    params:
      - tasks
      - policies
      - methods
      - fusions
      - conformal
      - calibration.split_seeds
      - report.main_modulation
    outs:
      - reports/eval/s${item.seed}
      - reports/bands/s${item.seed}
      - reports/decisions/s${item.seed}
      - reports/fused/s${item.seed}
      - models/detectors/s${item.seed}

  across-seeds:
    cmd: python -m pipeline across-seeds
    deps:
      - reports/eval
      - reports/decisions
      - reports/fused
      - data/scores
      - pipeline/__init__.py
      - pipeline/__main__.py
      - pipeline/calibration/__init__.py
      - pipeline/calibration/conformal.py
      - pipeline/calibration/fusion.py
      - pipeline/chunks/__init__.py
      - pipeline/chunks/entropy.py
      - pipeline/chunks/mmd.py
      - pipeline/core/__init__.py
      - pipeline/core/action_scale.py
      - pipeline/core/config.py
      - pipeline/core/declared.py
      - pipeline/core/device.py
      - pipeline/core/errors.py
      - pipeline/core/io.py
      - pipeline/core/params.py
      - pipeline/core/paths.py
      - pipeline/core/portable.py
      - pipeline/core/progress.py
      - pipeline/core/seeds.py
      - pipeline/dag.py
      - pipeline/evaluation/__init__.py
      - pipeline/evaluation/across_seeds.py
      - pipeline/evaluation/bootstrap.py
      - pipeline/evaluation/claims.py
      - pipeline/evaluation/metrics.py
      - pipeline/evaluation/ranking.py
      - pipeline/evaluation/study.py
      - pipeline/evaluation/summary.py
      - pipeline/evaluation/uncertainty.py
      - pipeline/policy/__init__.py
      - pipeline/policy/heads.py
      - pipeline/policy/unet.py
      - pipeline/scores
      - pipeline/stages/__init__.py
      - pipeline/stages/across_seeds.py
      - pipeline/stores/__init__.py
      - pipeline/stores/schema.py
      - pipeline/stores/tables.py
    params:
      - seeds
      - tasks
      - policies
      - conditions
      - methods
      - fusions
      - conformal
      - report.main_modulation
      - claims
    outs:
      - reports/claims.json

  report:
    cmd: python -m pipeline report
    deps:
      - reports/claims.json
      - reports/eval
      - reports/bands
      - reports/decisions
      - reports/fused
      - data/scores
      - data/splits
      - data/rollouts
      - pipeline/__init__.py
      - pipeline/__main__.py
      - pipeline/calibration/__init__.py
      - pipeline/calibration/conformal.py
      - pipeline/calibration/fusion.py
      - pipeline/chunks/__init__.py
      - pipeline/chunks/entropy.py
      - pipeline/chunks/mmd.py
      - pipeline/core/__init__.py
      - pipeline/core/action_scale.py
      - pipeline/core/config.py
      - pipeline/core/declared.py
      - pipeline/core/device.py
      - pipeline/core/errors.py
      - pipeline/core/io.py
      - pipeline/core/params.py
      - pipeline/core/paths.py
      - pipeline/core/portable.py
      - pipeline/core/progress.py
      - pipeline/core/seeds.py
      - pipeline/dag.py
      - pipeline/evaluation/__init__.py
      - pipeline/evaluation/bootstrap.py
      - pipeline/evaluation/calibration_size.py
      - pipeline/evaluation/inputs.py
      - pipeline/evaluation/metrics.py
      - pipeline/evaluation/ranking.py
      - pipeline/evaluation/recalibration.py
      - pipeline/evaluation/report_stats.py
      - pipeline/evaluation/significance.py
      - pipeline/evaluation/summary.py
      - pipeline/evaluation/table.py
      - pipeline/evaluation/uncertainty.py
      - pipeline/policy/__init__.py
      - pipeline/policy/heads.py
      - pipeline/policy/unet.py
      - pipeline/report
      - pipeline/scores
      - pipeline/sim/__init__.py
      - pipeline/sim/tasks.py
      - pipeline/stages/__init__.py
      - pipeline/stages/report.py
      - pipeline/stores/__init__.py
      - pipeline/stores/episodes.py
      - pipeline/stores/rollout_stores.py
      - pipeline/stores/schema.py
      - pipeline/stores/tables.py
    params:
      - seeds
      - tasks
      - policies
      - conditions
      - methods
      - fusions
      - calibration
      - conformal
      - report
    outs:
      - reports/index.html
      - reports/figures
      - reports/pdf
    metrics:
      - reports/metrics.json
    plots:
      - reports/plots/metrics.csv:
          template: bar_horizontal
          x: balanced_accuracy
          y: method
      - reports/plots/alpha_ablation.csv:
          x: alpha
          y: tpr
      - reports/plots/success_rate.csv:
          template: bar_horizontal
          x: success_rate
          y: condition

# FAIL-Detect pipeline. Fan-out lists come from params.yaml (tasks, policies, conditions, methods).
# Each stage declares exactly the params keys it reads (tests/test_dvc_yaml.py checks this).
stages:
  collect-demos:
    foreach: ${tasks}
    do:
      cmd: python -m pipeline collect-demos --task ${item}
      deps:
        - pipeline/sim
        - pipeline/stages/collect_demos.py
        - pipeline/store.py
        - pipeline/config.py
      params:
        - sim
        - demos
      outs:
        - data/demos/${item}.zarr

  train-policy:
    matrix:
      task: ${tasks}
      policy: ${policies}
    cmd: python -m pipeline train-policy --task ${item.task} --policy ${item.policy}
    deps:
      - data/demos/${item.task}.zarr
      - pipeline/policy
      - pipeline/stages/train_policy.py
    params:
      - seed
      - policy
    outs:
      - models/policy/${item.task}-${item.policy}
    plots:
      - reports/train/${item.task}-${item.policy}.csv:
          cache: false
          x: step
          y: loss

  rollouts:
    matrix:
      task: ${tasks}
      policy: ${policies}
      condition: ${conditions}
    cmd: python -m pipeline rollouts --task ${item.task} --policy ${item.policy} --condition ${item.condition}
    deps:
      - models/policy/${item.task}-${item.policy}
      - pipeline/rollout.py
      - pipeline/stac.py
      - pipeline/stages/rollouts.py
    params:
      - sim
      - rollouts
    outs:
      - data/rollouts/${item.task}-${item.policy}-${item.condition}.zarr

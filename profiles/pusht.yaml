# Push-T profile (2 cores, no GPU): gym-pusht's 2-D pushing task, flow-matching policy, 200 demos,
# 150 ID + 150 OOD rollouts; 25.2 min from scratch on 2 cores (Zen 5 EPYC, 2026-12-25; the profile may take 45, issue 53; docs/RESULTS.md). Run it with `python -m pipeline profile pusht && dvc repro` (README, "Push-T").
tasks: [pusht]
sim:
  mesh_detail: !delete   # robosuite's meshes only: Push-T draws its own scene

demos:
  n: 200   # 100 gave 0.18 ID success, 200 gave 0.52-0.54 on 50 rollouts (benchmarks/policy_levers.py --set pusht, unpinned trainings); the pipeline's own: 0.27-0.35 on 150 over five training seeds
policy:
  cameras: [top]
  camera_dropout: !replace {}
  train: {epochs: 16}   # 16 epochs of 200 demos (7,536 steps, 719 s on a Zen 5): 0.47 [0.39, 0.55] ID success on 150 rollouts, seed 0; 12 epochs: 0.35 for seed 0, 0.27-0.35 over five training seeds; 8 epochs: 0.13 (docs/RESULTS.md)
rollouts:
  n: {id: 150, ood: 150}   # add `object` to `conditions` (and here) for the block's mass and friction shift
  max_steps: !replace {pusht: 300} # gym-pusht's horizon (the expert succeeds in 155 steps on average)
  success_coverage: 0.9   # Push-T: a rollout succeeds above this goal coverage (gym-pusht: 0.95; 0.9 here, README "Push-T")
  perturbations: !replace
    ood: {name: camera_bump}   # the task's default: the view moved (6, 4) px and turned 2 degrees at t = 30 (benchmarks/pusht_shifts.py)
    object: {name: block_shift, mass_scale: 0.25, friction: 0.5}   # a quarter of the mass, pusher-block friction 0.5
scores:   # hyperparameters per method (CPU-sized; params-paper.yaml has the paper's); half the default profile's epochs: 200 demos give twice the windows, so the steps stay those of 100 demos at 30
  logpZO: {epochs: 15}
  logpO: {epochs: 15}
  RND: {epochs: 15}
  RND_OE: {epochs: 15}   # FIPER's training; CPU-sized nets (FIPER's: params-paper.yaml)
  CFM: {epochs: 15}
  DER: {epochs: 15}
  NatPN: {epochs: 15}
  SPARC: {fs: 10.0, dims: [0, 1]}   # Push-T runs at 10 Hz; the 2-d action is the pusher's target
calibration:
  n_pool: 90   # ID rollouts per calibration pool; the other 60 are ID test rollouts
  small_width_set: undefined   # until its policy succeeds more often (issue 53): 7 of 25 (seed, split) width sets held fewer than the 19 successes alpha = 0.05 needs; their decision metrics are undefined, not TPR 0 / TNR 1

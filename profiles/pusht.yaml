# Push-T profile (2 cores, no GPU): gym-pusht's 2-D pushing task, flow-matching policy, 300 demos,
# 150 ID + 150 OOD rollouts (the view shifted by half the task's camera bump); 38.8 min from scratch on 2 cores (Zen 5 EPYC, 2026-12-25; the profile may take 45, issue 53; docs/RESULTS.md). Run it with `python -m pipeline profile pusht && dvc repro` (README, "Push-T").
tasks: [pusht]
sim:
  mesh_detail: !delete   # robosuite's meshes only: Push-T draws its own scene

demos:
  n: 300   # at 16 epochs, training seed 0, pinned: 300 demos 0.80 [0.71, 0.87] ID success on 100 rollouts, 200 demos 0.45 (the pipeline's 16-epoch run; 24 epochs of 200: 0.54; at 200 demos EMA 0.999 0.38, an lr floor of 0.1 0.39, two frames 0.43; 300 demos at 48 px 0.66 [0.56, 0.75]) (benchmarks/policy_levers.py --set pusht, 2026-12-25, docs/RESULTS.md)
policy:
  cameras: [top]
  camera_dropout: !replace {}
  train: {epochs: 16}   # 16 epochs of 300 demos: ~11,300 steps, 1,378 s on a Zen 5 (12 epochs: 983 s, 0.56 [0.46, 0.65]; 200 demos: 7,536 steps, 719 s, 0.47 on 150 rollouts; 12 epochs of 200: 0.27-0.35 over five training seeds)
rollouts:
  n: {id: 150, ood: 150}   # add `object` to `conditions` (and here) for the block's mass and friction shift
  max_steps: !replace {pusht: 300} # gym-pusht's horizon (the expert succeeds in 155 steps on average)
  success_coverage: 0.9   # Push-T: a rollout succeeds above this goal coverage (gym-pusht: 0.95; 0.9 here, README "Push-T")
  perturbations: !replace
    ood: {name: camera_bump, offset: [3.0, 2.0, 1.0]}   # half the task's bump, (3, 2) px and 1 degree at t = 30: chosen on rollouts only (benchmarks/pusht_shifts.py, 100 ID seeds, this profile's seed-0 policy): 0.84x [0.72, 0.96] the unshifted success (the paper's bump on can: 0.86x); x0.75: 0.33x, the full bump 0.12x
    ood_hard: {name: camera_bump}   # the task's full bump, (6, 4) px and 2 degrees: a harder shift (0.12x the unshifted success); add `ood_hard` to `conditions` and to `n` to run it
    object: {name: block_shift, mass_scale: 0.25, friction: 0.5}   # a quarter of the mass, pusher-block friction 0.5
scores:   # hyperparameters per method (CPU-sized; params-paper.yaml has the paper's); a third of the default profile's epochs: 300 demos give three times the windows, so the steps stay those of 100 demos at 30
  logpZO: {epochs: 10}
  logpO: {epochs: 10}
  RND: {epochs: 10}
  RND_OE: {epochs: 10}   # FIPER's training; CPU-sized nets (FIPER's: params-paper.yaml)
  CFM: {epochs: 10}
  DER: {epochs: 10}
  NatPN: {epochs: 10}
  SPARC: {fs: 10.0, dims: [0, 1]}   # Push-T runs at 10 Hz; the 2-d action is the pusher's target
calibration:
  n_pool: 90   # ID rollouts per calibration pool; the other 60 are ID test rollouts
  small_width_set: undefined   # until its policy succeeds more often (issue 53): 7 of 25 (seed, split) width sets held fewer than the 19 successes alpha = 0.05 needs; their decision metrics are undefined, not TPR 0 / TNR 1

# profile: default. Written by `python -m pipeline profile default` from profiles/default.yaml:
# change a default there (then re-run the command), or a key here for one run (dvc exp run -S).
# Default CPU profile (2 cores, no GPU): the can task, flow-matching policy.
seeds: [0]   # training seeds: each trains its own policy, rollouts, scores and evaluation (s<N>/ folders); the demos are shared
tasks: [can]
policies: [flow]
conditions: [id, ood]
methods: [logpZO, logpO, RND, RND_OE, CFM, DER, NatPN, SPARC, STAC, ACE, PCA_kmeans, kNN, duration]   # duration: the length-only control

compute:
  threads: 2          # torch threads of a stage's main process (policy training, embed-demos, train-score, score); rollout workers use 1 each
  device: cpu         # auto | cpu | cuda; cpu here, so that every machine runs the same kernels as dvc.lock's results

sim:
  image_size: 64          # 84 in the paper; 64 is ~2.5x cheaper to render and train on 2 cores
  max_steps: {lift: 400, can: 400, square: 400, transport: 700, tool_hang: 700, pusht: 300}
  mesh_detail: 0.1   # robosuite visual-only meshes keep 10 % of their faces: frames ~2.5x cheaper on the CPU, physics unchanged (1: robosuite's)

demos:
  n: 50
  seed: 0                  # the demo set's own seed (training seeds share it; 0-9)
  workers: 2
  noise: {lift: 0.07, can: 0.06, square: 0.03, transport: 0.05, tool_hang: 0.02, pusht: 0.015}
  max_attempts_factor: 2.0
  source: scripted         # scripted | robomimic: demos.robomimic names each task's HDF5 file (under data/robomimic/)
  robomimic: {}            # e.g. {can: {path: data/robomimic/can_ph_image.hdf5, filter_key: null}}
  replay_tolerance: 0.05   # robomimic: a demo whose replayed actions drift further (max |qpos|) is reported

policy:
  cameras: [agentview, robot0_eye_in_hand]
  camera_dropout: {robot0_eye_in_hand: 0.4}   # modality dropout: some samples must act from agentview alone
  obs_horizon: 1       # T_O (2 in the paper): one frame halves renders per call and encoder cost
  pred_horizon: 16     # H
  action_horizon: 8    # H' (executed)
  crop: 64             # = image_size: no random-crop shift augmentation (with it the camera bump did not lower success)
  encoder: {channels: [16, 32, 32], blocks: 1, keypoints: 32, feature_dim: 64}
  unet: {down_dims: [32, 64, 128], kernel_size: 5, time_emb_dim: 64}   # 1.6 M; 64/128/256 costs 2x per step
  flow: {sample_steps: 5, train: {}}
  diffusion: {train_steps: 100, sample_steps: 5, sampler: ddim, prediction: sample, clip_sample: true, train: {}}   # predicting the clean chunk: 0.73 ID success on 30 rollouts where epsilon gave 0.13 at this budget; 5 DDIM steps = the flow's 5 Euler steps (docs/DESIGN.md)
  train: {epochs: 12, batch_size: 64, lr: 1.0e-3, weight_decay: 1.0e-6, warmup_steps: 100, ema_decay: 0.995, max_steps: null}   # 1,560 steps (16 until issue 36: the 30-minute budget on the AMD)

rollouts:
  n: {id: 100, ood: 100}   # add `light` to `conditions` (and here) for the lighting shift
  workers: 2
  backend: processes       # processes | ray (workers as Ray actors; `ray` below; pip install -e '.[ray]')
  stop_on_success: false   # (a) every rollout runs to the horizon, a success stays a success (the authors' protocol): length carries no information
  stac_samples: 8          # B; the paper uses 256 on a GPU (CPU cost: ~0.1 s per call at B=8)
  max_steps: {can: 250}    # rollout horizon, 32 policy calls (successes complete at ~140-245 steps); demos use sim.max_steps
  success_coverage: 0.95   # Push-T only: the goal coverage counted as success (gym-pusht's 0.95)
  frames_for: 10
  checkpoint_every: 10
  perturbations:
    ood: {name: camera_bump, offset: [0.0, 0.0, 0.10]}   # trigger: paper default per task (15 for can)
    light: {name: dim_lights, factor: 0.35}
  monitor: logpZO          # the monitor stage runs this method's exported detector inside the loop
  stop_on_detection: true  # ... and ends an episode at its first flag, as a deployment would
  monitor_n: {id: 10, ood: 10}   # seeds as in the rollouts stage (episode i here = episode i there)

ray:
  address: ""              # "": a private local Ray instance; "auto" or "ray://head:10001": an existing cluster
  num_gpus_per_worker: 0   # GPUs per rollout worker with compute.device cuda (0.125: 8 workers share a GPU)

scores:   # hyperparameters per method (CPU-sized; params-paper.yaml has the paper's)
  logpZO: {arch: mlp, hidden: 256, layers: 3, epochs: 30, batch_size: 256, lr: 1.0e-3, unet: {down_dims: [32, 64, 128], kernel_size: 5, time_dim: 32, row: 10}}
  logpO: {arch: mlp, hidden: 256, layers: 3, epochs: 30, batch_size: 256, lr: 1.0e-3, mode: one_step, probes: 4, ode_steps: 8, unet: {down_dims: [32, 64, 128], kernel_size: 5, time_dim: 32, row: 10}}
  RND: {arch: mlp, hidden: 256, embed_dim: 64, epochs: 30, batch_size: 256, lr: 1.0e-3, unet: {down_dims: [32, 64, 128], kernel_size: 5, time_dim: 32}}
  RND_OE: {target: [256, 512, 1024], predictor: [256, 512, 1024, 512, 256], out_dim: 128, epochs: 30, batch_size: 256, lr: 1.0e-4, weight_decay: 1.0e-5, min_lr: 1.0e-6, holdout: 0.1, patience: 10}   # FIPER's training; CPU-sized nets (FIPER's: params-paper.yaml)
  CFM: {arch: mlp, hidden: 256, layers: 3, epochs: 30, batch_size: 256, lr: 1.0e-3, consistency: 1.0, consistency_style: velocity, delta: 0.05, path_points: 8, unet: {down_dims: [32, 64, 128], kernel_size: 5, time_dim: 32, row: 10}}
  DER: {arch: mlp, covariance: diagonal, hidden: 256, epochs: 30, batch_size: 256, lr: 1.0e-3, reg: 0.01, activation: tanh, epistemic: nu, unet: {down_dims: [32, 64, 128], kernel_size: 5, time_dim: 32, row: 10}}
  NatPN: {latent_dim: 16, clusters: 64, hidden: 128, transforms: 2, encoder: linear, epochs: 30, batch_size: 256, lr: 1.0e-3, entropy_reg: 1.0e-5, flow_weight: 1.0, flow: maf, budget: log_n}
  SPARC: {fs: 20.0, dims: [0, 1, 2]}
  STAC: {units: env}      # compare sampled chunks in env units (the authors') or normalized
  ACE: {cell_fraction: 0.03}   # FIPER's action-chunk entropy of the B STAC samples: bits over a grid of 0.03 x the demo paths' range (FIPER's)
  VFD: {epochs: 8, batch_size: 64, lr: 1.0e-3, weight_decay: 1.0e-6, seed_offset: 1, path_points: 5}   # not in methods (cost): dvc exp run -S 'methods=[...,VFD]' (README)
  PCA_kmeans: {variance: 0.99, clusters: 64, n_init: 3}
  kNN: {k: 1, features: l2}   # distance to the nearest demo embedding, unit-length rows (Sun et al. 2022)
  duration: {}       # the length-only control: score = env steps elapsed

fusions:   # calibrated methods combined into one detector (docs/DESIGN.md, "Fusion", "Combination"): flags/fiper each at alpha (and) or alpha/M (or); combined: one band on a statistic of the standardized scores; `of` left out = every method but the control
  - {name: FIPER, of: [RND_OE, ACE], rule: and, window: 3, style: fiper, threshold: peak}   # FIPER as released: RND-OE AND ACE, each summed over 3 calls, over a constant threshold of the successes' peaks
  - {name: FIPER_step, of: [RND_OE, ACE], rule: and, window: 3, style: fiper, threshold: step}   # FIPER with its per-step threshold: on can (seed 0) 0.79-0.81 ID balanced accuracy at windows 1-10 where peak sat at 0.50-0.52 (python -m tools.fiper_windows; docs/RESULTS.md); w = 3 kept: the window moved it by <= 0.013, inside the split seeds' spread, and choosing it on those test numbers would select on the test set
  - {name: logpZO_or_STAC, of: [logpZO, STAC], rule: or, window: 1, style: flags}
  - {name: min_p, rule: or, window: 1, style: flags}   # Bonferroni's min-p over every method, each at alpha/M: needs M/alpha - 1 width-set successes (239 for 12 methods at 0.05), so it cannot flag at this profile's ~34
  - {name: combined_mean, rule: mean, window: 1, style: combined, standardize: tfunc}   # exact: the mean of the methods' (D - mu)/s (mean set), one band on the width set
  - {name: combined_max, rule: max, window: 1, style: combined, standardize: tfunc}    # exact: their max

calibration:
  split_seeds: [0, 1, 2, 3, 4]
  n_pool: 60               # ID rollouts per calibration pool; the other 40 are ID test rollouts
  mean_fraction: 0.3
  ood_pool_fraction: 0.5   # setting-dependent bands calibrate on half of each shifted condition
  pool_failures: test   # a pool's failures join the test set (calibration uses successes only): ~2x the ID test failures
  small_width_set: error   # an ID width set with too few successes for a finite band at conformal.alpha stops the split stage, naming the counts (`undefined`: go on, that split seed's TPR/TNR undefined)

conformal:
  alpha: 0.05
  alphas: [0.01, 0.025, 0.05, 0.1, 0.2, 0.3]
  modulations: [tfunc, const, robust]
  min_active: 3
  quantile: rank           # `linear` reproduces the authors' np.quantile
  legacy_sign: false       # `true`: mu - D, the paper's appendix and the authors' pre-cp_hotfix code (their current code uses D - mu, as here)
  transform: symlog       # sign(x) log(1+|x|) of every score curve before a band (`none`: raw scores); chosen by measurement, docs/DESIGN.md
  smooth: 3               # running mean over the last 3 calls before a band (1: none); chosen by measurement, docs/DESIGN.md
  robust_quantile: 0.5    # the `robust` modulation: this quantile of |D - mu| instead of tfunc's max

report:
  main_modulation: tfunc
  physical_examples: 3
  bar_metrics: [balanced_accuracy, weighted_accuracy, tpr, tnr, time_matched_auroc, earliness, twa, detection_time]
  calibration_sizes: [10, 20, 30, 40, all]   # the calibration-size sweep: successes drawn from each split's mean + width sets
  calibration_draws: 5   # draws per size and split seed
  recalibration_max_width: 20   # online recalibration replay: the latest 20 width-set scores (null: all)
  recalibration_bin: 10          # its x-axis bins (successes added)

claims:   # the across-seeds stage's decision rules (docs/DESIGN.md, "Claims"), fixed before a study
  fpr_margin: 0.025        # FPR <= alpha is supported when every detector's upper 95 % bound is <= alpha + 0.025
  difference: 0.05         # the power statement: seeds to resolve a 0.05 balanced-accuracy difference
  max_seeds: 50            # more than this is "not resolvable at this variance"

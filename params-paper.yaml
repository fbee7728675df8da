# Paper profile (Xu et al., RSS 2025): can, square, transport and tool_hang, both policies, 200 demos, paper-size
# networks, 2,000 ID + 2,000 OOD rollouts, B = 256 STAC samples. Sized for a GPU machine with
# many cores; on the 2-core CPU it would take days (see README, "Profiles").
#   cp params-paper.yaml params.yaml && dvc repro
# or, leaving params.yaml alone:  dvc exp run -S ... (one -S per key below that differs)
seeds: [0]   # training seeds: each trains its own policy, rollouts, scores and evaluation (s<N>/ folders); the demos are shared
tasks: [can, square, transport, tool_hang]   # tool_hang has no scripted expert: its demos come from robomimic (demos below)
policies: [flow, diffusion]
conditions: [id, ood]
methods: [logpZO, logpO, RND, RND_OE, CFM, DER, NatPN, SPARC, STAC, ACE, VFD, PCA_kmeans, kNN, duration]   # duration: the length-only control

compute:
  threads: 8          # torch threads of a stage's main process (policy training, embed-demos, train-score, score); rollout workers use 1 each
  device: auto        # auto | cpu | cuda (auto: cuda when torch sees a GPU, else the CPU)

sim:
  image_size: 84
  max_steps: {lift: 400, can: 400, square: 400, transport: 700, tool_hang: 700, pusht: 300}
  mesh_detail: 1.0   # robosuite's full visual meshes

demos:
  n: 200
  seed: 0                  # the demo set's own seed (training seeds share it; 0-9)
  workers: 16
  noise: {lift: 0.07, can: 0.06, square: 0.03, transport: 0.05, tool_hang: 0.02, pusht: 0.015}
  max_attempts_factor: 2.0
  # the paper trains on robomimic's proficient-human demos; tool_hang needs them (no scripted expert): download
  # tool_hang_ph's image.hdf5 to data/robomimic/ (robomimic's download script). Set the other tasks to robomimic
  # too (and add their files) to train on human demos everywhere.
  source: {can: scripted, square: scripted, transport: scripted, tool_hang: robomimic}
  robomimic: {tool_hang: {path: data/robomimic/tool_hang_ph_image.hdf5, filter_key: null}}
  replay_tolerance: 0.05   # robomimic: a demo whose replayed actions drift further (max |qpos|) is reported

policy:
  cameras:   # robomimic's image keys per task (the authors' configs)
    can: [agentview, robot0_eye_in_hand]
    square: [agentview, robot0_eye_in_hand]
    transport: [shouldercamera0, shouldercamera1, robot0_eye_in_hand, robot1_eye_in_hand]
    tool_hang: [sideview, robot0_eye_in_hand]
  camera_dropout: {}
  obs_horizon: 2
  pred_horizon: 16
  action_horizon: 8
  crop: 76
  # ResNet18-like GroupNorm encoder with spatial softmax, diffusion_policy's UNet1D sizes
  encoder: {channels: [64, 64, 128, 256, 512], blocks: 2, keypoints: 32, feature_dim: 64}
  unet: {down_dims: [256, 512, 1024], kernel_size: 5, time_emb_dim: 128}
  flow: {sample_steps: 10, train: {}}
  diffusion: {train_steps: 100, sample_steps: 100, sampler: ddpm, prediction: epsilon, clip_sample: true, train: {}}   # diffusion_policy's epsilon at 600 epochs; the CPU profile's 16 epochs need `sample`
  train: {epochs: 600, batch_size: 64, lr: 1.0e-4, weight_decay: 1.0e-6, warmup_steps: 500, ema_decay: 0.9999, max_steps: null}

rollouts:
  n: {id: 2000, ood: 2000}
  workers: 16
  backend: processes       # processes | ray (workers as Ray actors; `ray` below; pip install -e '.[ray]')
  stop_on_success: false   # (a) every rollout runs to the horizon, a success stays a success (the authors' protocol): length carries no information
  stac_samples: 256
  frames_for: 10
  checkpoint_every: 50
  max_steps: {can: 400, square: 400, transport: 700, tool_hang: 700}
  success_coverage: 0.95   # Push-T only: the goal coverage counted as success (gym-pusht's 0.95)
  perturbations:
    # each task's default bump (pipeline/sim/tasks.py): agentview 10 cm up at t = 15 (can) / 50 (square); the authors'
    # shouldercamera0 +0.10 m (transport) and sideview +0.02 m (tool_hang) along x at t = 50. variant: paper gives
    # tool_hang the paper's 10 cm instead.
    ood: {name: camera_bump, variant: authors}
    light: {name: dim_lights, factor: 0.35}
  monitor: logpZO
  stop_on_detection: true
  monitor_n: {id: 100, ood: 100}

ray:
  address: ""              # "": a private local Ray instance; "auto" or "ray://head:10001": an existing cluster
  num_gpus_per_worker: 0   # with backend ray and a GPU: 0.125 (16 workers share 2 GPUs; each sampling call is small)

scores:
  logpZO: {arch: unet, hidden: 512, layers: 4, epochs: 500, batch_size: 128, lr: 1.0e-4, unet: {down_dims: [256, 512, 1024], kernel_size: 5, time_dim: 128, row: 10}}
  logpO: {arch: unet, hidden: 512, layers: 4, epochs: 200, batch_size: 128, lr: 1.0e-4, mode: one_step, probes: 8, ode_steps: 16, unet: {down_dims: [256, 512, 1024], kernel_size: 5, time_dim: 128, row: 10}}
  RND: {arch: unet, hidden: 512, embed_dim: 128, epochs: 200, batch_size: 128, lr: 1.0e-4, unet: {down_dims: [256, 512, 1024], kernel_size: 5, time_dim: 128}}
  RND_OE: {target: [1024, 2048, 4096], predictor: [1024, 2048, 4096, 2048, 1024], out_dim: 512, epochs: 200, batch_size: 256, lr: 1.0e-4, weight_decay: 1.0e-5, min_lr: 1.0e-6, holdout: 0.1, patience: 10}   # FIPER's nets and training
  CFM: {arch: unet, hidden: 512, layers: 4, epochs: 200, batch_size: 128, lr: 1.0e-4, consistency: 0.01, consistency_style: endpoint, delta: 5.0e-3, path_points: 16, unet: {down_dims: [256, 512, 1024], kernel_size: 5, time_dim: 128, row: 10}}
  DER: {arch: unet, covariance: full, hidden: 512, epochs: 200, batch_size: 128, lr: 1.0e-4, reg: 0.0, activation: tanh, epistemic: nu, unet: {down_dims: [256, 512, 1024], kernel_size: 5, time_dim: 128, row: 10}}
  NatPN: {latent_dim: 16, clusters: 64, hidden: 64, transforms: 16, encoder: tabular, epochs: 1000, batch_size: 128, lr: 1.0e-3, entropy_reg: 1.0e-5, flow_weight: 0.0, flow: radial, budget: normal}
  SPARC: {fs: 20.0, dims: [0, 1, 2]}
  STAC: {units: env}      # compare sampled chunks in env units (the authors') or normalized
  ACE: {cell_fraction: 0.03}   # FIPER's action-chunk entropy of the B STAC samples: bits over a grid of 0.03 x the demo paths' range (FIPER's)
  VFD: {epochs: 100, batch_size: 256, lr: 1.0e-4, weight_decay: 1.0e-6, seed_offset: 1, path_points: 10}   # velocity-field disagreement with a twin head (flow policies only)
  PCA_kmeans: {variance: 0.99, clusters: 64, n_init: 10}
  kNN: {k: 1, features: l2}   # distance to the nearest demo embedding, unit-length rows (Sun et al. 2022)
  duration: {}       # the length-only control: score = env steps elapsed

fusions:   # two calibrated methods combined into one detector (docs/DESIGN.md, "Fusion"): each at alpha (and) or alpha/2 (or); style fiper (FIPER's code) or flags
  - {name: FIPER, of: [RND_OE, ACE], rule: and, window: 3, style: fiper, threshold: peak}   # FIPER as released: RND-OE AND ACE, each summed over 3 calls, over a constant threshold of the successes' peaks
  - {name: logpZO_or_STAC, of: [logpZO, STAC], rule: or, window: 1, style: flags}

calibration:
  split_seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  n_pool: 1000             # ID rollouts per calibration pool; the other 1,000 are ID test rollouts
  mean_fraction: 0.3
  ood_pool_fraction: 0.5
  pool_failures: unused   # the paper's simulation protocol: pool failures unused

conformal:
  alpha: 0.05
  alphas: [0.01, 0.025, 0.05, 0.1, 0.2, 0.3]
  modulations: [tfunc, const, robust]
  min_active: 10
  quantile: rank
  legacy_sign: false
  transform: none         # the paper's band on raw scores (the CPU profile uses symlog + a 3-call mean for its small calibration sets)
  smooth: 1
  robust_quantile: 0.5    # the `robust` modulation: this quantile of |D - mu| instead of tfunc's max

report:
  main_modulation: tfunc
  physical_examples: 3
  bar_metrics: [balanced_accuracy, weighted_accuracy, tpr, tnr, time_matched_auroc, earliness, twa, detection_time]
  calibration_sizes: [10, 20, 40, 100, 300, all]   # the calibration-size sweep: successes drawn from each split's mean + width sets
  calibration_draws: 5   # draws per size and split seed
  recalibration_max_width: 200   # online recalibration replay: the latest 200 width-set scores (null: all)
  recalibration_bin: 100          # its x-axis bins (successes added)

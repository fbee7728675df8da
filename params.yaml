# Default CPU profile (2 cores, no GPU): the can task, flow-matching policy.
seed: 0
tasks: [can]
policies: [flow]
conditions: [id, ood]
methods: [logpZO, logpO, RND, CFM, DER, NatPN, SPARC, STAC, PCA_kmeans]

sim:
  image_size: 84
  max_steps: {lift: 400, can: 400, square: 400}

demos:
  n: 50
  workers: 2
  noise: {lift: 0.07, can: 0.06, square: 0.03}
  max_attempts_factor: 2.0

policy:
  obs_horizon: 2       # T_O
  pred_horizon: 16     # H
  action_horizon: 8    # H' (executed)
  crop: 76
  encoder: {channels: [16, 32, 32], blocks: 1, keypoints: 32, feature_dim: 64}
  unet: {down_dims: [64, 128, 256], kernel_size: 5, time_emb_dim: 64}
  flow: {sample_steps: 5}
  diffusion: {train_steps: 100, sample_steps: 10, sampler: ddim}
  train: {epochs: 12, batch_size: 64, lr: 1.0e-3, weight_decay: 1.0e-6, warmup_steps: 100, ema_decay: 0.995, threads: 2, max_steps: null}

rollouts:
  n: {id: 100, ood: 100}   # add `light` to `conditions` (and here) for the lighting shift
  workers: 2
  stop_on_success: true
  stac_samples: 8          # B; the paper uses 256 on a GPU (CPU cost: ~0.1 s per call at B=8)
  max_steps: {can: 300}    # rollout horizon (successes take ~140-190 steps); demos use sim.max_steps
  frames_for: 10
  checkpoint_every: 10
  perturbations:
    ood: {name: camera_bump, offset: [0.0, 0.0, 0.10]}   # trigger: paper default per task (15 for can)
    light: {name: dim_lights, factor: 0.35}

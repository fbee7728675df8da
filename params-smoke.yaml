# Smoke profile: the full DAG on lift in a few minutes (used by the end-to-end test).
seed: 0
tasks: [lift]
policies: [flow]
conditions: [id, ood]
methods: [logpZO, logpO, RND, CFM, DER, NatPN, SPARC, STAC, PCA_kmeans]

sim:
  image_size: 84
  max_steps: {lift: 120, can: 400, square: 400}

demos:
  n: 4
  workers: 2
  noise: {lift: 0.07, can: 0.06, square: 0.04}
  max_attempts_factor: 2.0

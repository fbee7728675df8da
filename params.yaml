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
  noise: {lift: 0.07, can: 0.06, square: 0.04}
  max_attempts_factor: 2.0

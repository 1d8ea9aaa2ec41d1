run:
  algo: redq_lfd
  task: Walker2d-v5
  demos: expert
  demos_dir: null
  fetch_demos: true
  seed: 20
  steps: 100000
  eval_every: 2000
  eval_episodes: 10
  checkpoint_every: 10000
  threads: 1
  device: cpu
  precision: fp32
  compile: false
params:
  hidden:
  - 256
  - 256
  num_critics: 10
  num_target_critics: 2
  actor_q: mean
  utd: 1
  policy_delay: 2
  gamma: 0.99
  tau: 0.005
  batch_size: 256
  actor_lr: 0.001
  critic_lr: 0.001
  target_noise: 0.2
  target_noise_clip: 0.5
  exploration_noise: 0.1
  start_steps: 10000
  buffer_capacity: 1000000
  critic_init: authors
  truncation_terminal: false
  pretrain_steps: 20000

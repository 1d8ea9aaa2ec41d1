run:
  algo: awac
  task: Hopper-v5
  demos: expert
  demos_dir: /work/shared/demos
  fetch_demos: false
  seed: 20
  steps: 30000
  eval_every: 2000
  eval_episodes: 10
  checkpoint_every: 10000
  threads: 1
  device: auto
  precision: fp32
params:
  actor_hidden:
  - 256
  - 256
  - 256
  - 256
  critic_hidden:
  - 256
  - 256
  num_critics: 2
  gamma: 0.99
  tau: 0.005
  batch_size: 1024
  actor_lr: 0.0003
  critic_lr: 0.0003
  actor_weight_decay: 0.0001
  log_std_min: -6.0
  log_std_max: 0.0
  state_dependent_std: false
  action_eps: 0.0001
  critic_init: linear
  start_steps: 0
  buffer_capacity: 1000000
  pretrain_steps: 10000
  awac_lambda: 1.0
  weights: softmax
  exp_adv_max: 100.0

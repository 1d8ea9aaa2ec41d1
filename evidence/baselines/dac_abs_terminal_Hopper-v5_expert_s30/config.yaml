run:
  algo: dac
  task: Hopper-v5
  demos: expert
  demos_dir: /work/shared/demos
  fetch_demos: false
  seed: 30
  steps: 30000
  eval_every: 2000
  eval_episodes: 10
  checkpoint_every: 10000
  threads: 1
  device: auto
  precision: fp32
params:
  hidden:
  - 256
  - 256
  num_critics: 2
  num_target_critics: 2
  actor_q: first
  utd: 1
  policy_delay: 2
  gamma: 0.99
  tau: 0.005
  batch_size: 100
  actor_lr: 0.0003
  critic_lr: 0.0003
  target_noise: 0.2
  target_noise_clip: 0.5
  exploration_noise: 0.1
  start_steps: 10000
  buffer_capacity: 1000000
  critic_init: linear
  update_during_start: false
  disc_hidden:
  - 256
  - 256
  disc_lr: 0.0003
  disc_every: 500
  disc_steps: 10
  grad_penalty: 10.0
  disc_entropy: 0.001
  reward_max: 4.605
  env_reward_coef: 0.0
  disc_reward_coef: 1.0
  absorbing_terminal: true

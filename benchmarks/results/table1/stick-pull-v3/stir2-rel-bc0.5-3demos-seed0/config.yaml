options:
  task: metaworld/stick-pull-v3
  method: stir2
  demos: r2wrap/metaworld-stick-pull-v3/expert-v0
  demo_episodes: 3
  steps: 25000
  seed: 0
  eval_every: 2500
  eval_episodes: 50
  eval_seed: null
  checkpoint_every: 2500
  run_dir: runs/table1/stick-pull-v3/stir2-rel-bc0.5-3demos-seed0
  hyper:
    lambda_bc: 0.5
  env_options:
    relative_features: true
  progress: false
  threads: 1
resolved_hyper:
  learning_rate: 0.001
  buffer_size: 100000
  learning_starts: 1000
  batch_size: 64
  tau: 0.005
  gamma: 0.95
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto_0.2
  net_arch:
  - 64
  - 64
  weight_decay: 0.0001
  demo_fraction: null
  critic_layer_norm: false
  n_critics: 2
  her: false
  horizon: 5
  bonus: null
  success_reward: 100.0
  mode: add
  adaptive: true
  decay: true
  n_steps: 5
  lambda_n: 1.0
  lambda_bc: 0.5
  q_filter: false
  demo_batch_size: 64
  sail_alpha: 0.9
  sail_clip: 1.0

options:
  task: metaworld/stick-pull-v3
  method: rlpd
  demos: r2wrap/metaworld-stick-pull-v3/expert-v0
  demo_episodes: 10
  steps: 25000
  seed: 2
  eval_every: 2500
  eval_episodes: 50
  eval_seed: null
  checkpoint_every: 2500
  run_dir: runs/table1/stick-pull-v3/rlpd-rel-10demos-seed2
  hyper: {}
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
  gradient_steps: 2
  ent_coef: auto_0.2
  net_arch:
  - 64
  - 64
  weight_decay: 0.0001
  demo_fraction: 0.5
  critic_layer_norm: true
  n_critics: 10
  her: false
  target_critics: 2
  r2_labels: false
  horizon: 5
  bonus: null
  success_reward: 100.0
  mode: add
  adaptive: true
  decay: true

options:
  task: metaworld/reach-v3
  method: r2
  demos: r2wrap/metaworld-reach-v3/expert-v0
  demo_episodes: null
  steps: 25000
  seed: 0
  eval_every: 2500
  eval_episodes: 50
  eval_seed: null
  checkpoint_every: 2500
  run_dir: runs/table1/reach-v3/r2-rel-ln-seed0
  hyper:
    critic_layer_norm: true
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
  demo_fraction: 0.5
  critic_layer_norm: true
  n_critics: 2
  her: false
  horizon: 5
  bonus: null
  success_reward: 100.0
  mode: add
  adaptive: true
  decay: true

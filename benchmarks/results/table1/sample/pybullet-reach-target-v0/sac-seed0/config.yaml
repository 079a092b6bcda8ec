options:
  task: pybullet/reach-target-v0
  method: sac
  demos: null
  demo_episodes: null
  steps: 15000
  seed: 0
  eval_every: 2500
  eval_episodes: 50
  eval_seed: null
  checkpoint_every: 2500
  run_dir: runs/table1/pybullet-reach-target-v0/sac-seed0
  hyper: {}
  env_options: {}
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
  demo_fraction: 0.0
  critic_layer_norm: false
  n_critics: 2

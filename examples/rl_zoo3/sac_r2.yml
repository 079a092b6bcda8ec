# SAC with R² in rl-zoo3, from this file alone: the R² replay buffer (demonstrations half of every
# batch, labelled by the buffer itself from their dataset id), the env in R² form (R = 100 on
# success, the episode ends there), and r2wrap train --method r2's settings with its LayerNorm
# critic, on raw observations (see README.md beside this file).
#
#   python -m rl_zoo3.train --algo sac --env r2wrap/MetaWorld-button-press-v3 --gym-packages r2wrap.tasks \
#       --conf-file examples/rl_zoo3/sac_r2.yml -n 25000 --num-threads 1 --save-replay-buffer
#
# rl-zoo3 eval()s a `replay_buffer_class` string inside its own module, where only the modules it
# imported are names: `importlib` is one of them, so the class is named through it.

r2wrap/MetaWorld-button-press-v3: &r2
  n_timesteps: 25000
  policy: r2wrap.baselines.rlpd.LayerNormSACPolicy  # a LayerNorm critic; "MlpPolicy" for the paper's
  policy_kwargs: "dict(net_arch=[64, 64], optimizer_kwargs=dict(weight_decay=1e-4))"
  learning_rate: !!float 1e-3
  buffer_size: 100000
  learning_starts: 1000
  batch_size: 64
  tau: 0.005
  gamma: 0.95
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto_0.2
  env_wrapper:
    - r2wrap.RewardRelabelWrapper:
        terminate_on_success: true
        gamma: 0.95  # the learner's: the wrapper reports the bonus bound for it
        horizon: 5
  replay_buffer_class: importlib.import_module("r2wrap.sb3").R2DemoMixReplayBuffer
  replay_buffer_kwargs:
    demos: r2wrap/metaworld-button-press-v3/expert-v0  # loaded and R²-labelled by the buffer
    demo_fraction: 0.5
    horizon: 5
    gamma: 0.95  # SB3 does not hand its gamma to a replay_buffer_class
  callback: r2wrap.sb3.EpisodeCutCallback  # cuts the episodes a learn() start abandons; checks gamma

r2wrap/MetaWorld-reach-v3:
  <<: *r2
  replay_buffer_kwargs:
    demos: r2wrap/metaworld-reach-v3/expert-v0
    demo_fraction: 0.5
    horizon: 5
    gamma: 0.95

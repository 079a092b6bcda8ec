# The probe rows of the Table 1 tasks: the Table 1 grid (table1.yaml: budgets, evaluation, the paper's
# settings) with one or a few settings changed, each row named by its change. A row runs on the tasks
# and seeds it lists (default: every task here, seeds 0-2).
#   -rel        the goal-relative features (env.relative_features: goal - hand, goal - object,
#               object - hand and their lengths appended to Meta-World's 39 numbers)
#   -ln         a LayerNorm critic (critic_layer_norm)     -q10   10 critics      -utd2  2 updates a step
#   -bN         a constant bonus cap b = N                 -bcN   lambda_bc = N   -lr*   learning_rate
#   -ent0.1     ent_coef 0.1                               -fixedb  no adaptive b, no decay
#   -fixedgoal  one fixed goal (num_goals 1, goal_seed 0)  rlpd-r2  RLPD's learner on R²'s labels
#   -v1         reach-v3's fingers-aimed demos (expert-v1) instead of Meta-World's hand-aimed ones
#   r2wrap bench run benchmarks/table1_probes.yaml --out runs/table1 --csv benchmarks/results/table1/results.csv
name: table1-probes
tasks:
  metaworld/reach-v3: {steps: 25000, folder: reach-v3}
  metaworld/button-press-v3: {steps: 25000, folder: button-press-v3}
  metaworld/drawer-close-v3: {steps: 15000, folder: drawer-close-v3}
  metaworld/sweep-into-v3: {steps: 50000, folder: sweep-into-v3}
seeds: [0, 1, 2]
recipe: paper
demos: auto
eval_every: 2500
eval_episodes: 50
checkpoint_every: 2500
methods:
  # the goal-relative features, and with them a LayerNorm critic
  r2-rel: {method: r2, env.relative_features: true, seeds: {metaworld/reach-v3: [0, 1, 2], metaworld/button-press-v3: [0, 1, 2], metaworld/sweep-into-v3: [0]}}
  r2-rel-ln: {method: r2, critic_layer_norm: true, env.relative_features: true}
  stir2-rel: {method: stir2, env.relative_features: true, tasks: [metaworld/reach-v3, metaworld/button-press-v3, metaworld/drawer-close-v3]}
  sac-rel: {method: sac, env.relative_features: true, tasks: [metaworld/reach-v3], seeds: [0]}
  demo-rel: {method: demo, env.relative_features: true, tasks: [metaworld/reach-v3], seeds: [0]}
  bc-rel: {method: bc, env.relative_features: true, tasks: [metaworld/reach-v3], seeds: [0]}
  bconly-rel: {method: bconly, env.relative_features: true, tasks: [metaworld/reach-v3], seeds: [0]}
  # reach-v3 on the fingers-aimed demos
  r2-v1: {method: r2, demos: r2wrap/metaworld-reach-v3/expert-v1, tasks: [metaworld/reach-v3]}
  stir2-v1: {method: stir2, demos: r2wrap/metaworld-reach-v3/expert-v1, tasks: [metaworld/reach-v3]}
  stir2-ln-v1: {method: stir2, critic_layer_norm: true, demos: r2wrap/metaworld-reach-v3/expert-v1, tasks: [metaworld/reach-v3], seeds: [0]}
  bc-v1: {method: bc, demos: r2wrap/metaworld-reach-v3/expert-v1, tasks: [metaworld/reach-v3], seeds: [0]}
  rlpd-v1: {method: rlpd, demos: r2wrap/metaworld-reach-v3/expert-v1, tasks: [metaworld/reach-v3]}
  rlpd-r2-v1: {method: rlpd, demos: r2wrap/metaworld-reach-v3/expert-v1, r2_labels: true, tasks: [metaworld/reach-v3]}
  # plain SAC-R² on reach-v3's raw observation
  r2-ln: {method: r2, critic_layer_norm: true, tasks: [metaworld/reach-v3], seeds: [0]}
  r2-ln-q10-utd2: {method: r2, critic_layer_norm: true, gradient_steps: 2, n_critics: 10, tasks: [metaworld/reach-v3], seeds: [0]}
  r2-b5: {method: r2, bonus: 5, tasks: [metaworld/reach-v3], seeds: [0]}
  r2-lr5e-3: {method: r2, learning_rate: 0.005, tasks: [metaworld/reach-v3], seeds: [0]}
  r2-fixedgoal: {method: r2, env.goal_seed: 0, env.num_goals: 1, tasks: [metaworld/reach-v3], seeds: [0]}
  rlpd-r2: {method: rlpd, r2_labels: true, tasks: [metaworld/reach-v3]}
  # the STIR² dip on reach-v3's raw observation
  stir2-ln: {method: stir2, critic_layer_norm: true, tasks: [metaworld/reach-v3]}
  stir2-ln-ent0.1: {method: stir2, critic_layer_norm: true, ent_coef: 0.1, tasks: [metaworld/reach-v3]}
  stir2-ln-q10: {method: stir2, critic_layer_norm: true, n_critics: 10, tasks: [metaworld/reach-v3], seeds: [1]}
  stir2-ln-bc20: {method: stir2, critic_layer_norm: true, lambda_bc: 20, tasks: [metaworld/reach-v3], seeds: [1]}
  stir2-ln-lr3e-4: {method: stir2, critic_layer_norm: true, learning_rate: 0.0003, tasks: [metaworld/reach-v3], seeds: [1]}
  stir2-ln-fixedb: {method: stir2, adaptive: false, critic_layer_norm: true, decay: false, tasks: [metaworld/reach-v3], seeds: [1]}
  stir2-ln-b3.5: {method: stir2, bonus: 3.5, critic_layer_norm: true, tasks: [metaworld/reach-v3], seeds: [1]}
  stir2-ln-b5: {method: stir2, bonus: 5, critic_layer_norm: true, tasks: [metaworld/reach-v3], seeds: [0]}
  stir2-fixedgoal: {method: stir2, env.goal_seed: 0, env.num_goals: 1, tasks: [metaworld/reach-v3], seeds: [0]}
  ibrl-ln: {method: ibrl, critic_layer_norm: true, tasks: [metaworld/reach-v3], seeds: [1]}
  ibrl-ln-bc2: {method: ibrl, bc_updates: 10000, critic_layer_norm: true, lambda_bc: 2, tasks: [metaworld/reach-v3], seeds: [1]}

# The few-demo tasks (IBRL's and MoDem's Meta-World set) with the first 3 or 10 episodes of each
# task's 100-episode expert dataset (demo_episodes; the -3demos / -10demos suffix), 25k steps, the
# Table 1 grid's evaluation and the paper's settings. 25k steps, not the 100k of those papers: a
# 100k-step STIR² run took 31 minutes beside a second run, so the grid's 120 core rows would take
# about 30 hours on 2 cores; the -100k rows run one pair longer. The datasets are built, not
# shipped: bash datasets/hard_task_datasets.sh.
#   -rel  the goal-relative features     -ln  a LayerNorm critic     -cqlW  cql_weight W
#   -bcN  STIR²'s lambda_bc N (its default 2)     -bc20k  ibrl's bc_updates 20000
#   r2wrap bench run benchmarks/few_demo.yaml --out runs/table1 --csv benchmarks/results/table1/results.csv
name: few-demo
tasks:
  metaworld/assembly-v3: {folder: assembly-v3}
  metaworld/box-close-v3: {folder: box-close-v3}
  metaworld/coffee-push-v3: {folder: coffee-push-v3}
  metaworld/stick-pull-v3: {folder: stick-pull-v3}
seeds: [0, 1, 2]
recipe: paper
steps: 25000
demos: auto
eval_every: 2500
eval_episodes: 50
checkpoint_every: 2500
methods:
  # 3 demos
  bconly-3demos: {method: bconly, demo_episodes: 3}
  bconly-rel-3demos: {method: bconly, demo_episodes: 3, env.relative_features: true}
  stir2-rel-3demos: {method: stir2, demo_episodes: 3, env.relative_features: true}
  rlpd-rel-3demos: {method: rlpd, demo_episodes: 3, env.relative_features: true}
  r2-rel-ln-3demos: {method: r2, critic_layer_norm: true, demo_episodes: 3, env.relative_features: true}
  stir2-3demos: {method: stir2, demo_episodes: 3, tasks: [metaworld/assembly-v3, metaworld/box-close-v3, metaworld/coffee-push-v3], seeds: [0]}
  rlpd-3demos: {method: rlpd, demo_episodes: 3, tasks: [metaworld/assembly-v3, metaworld/coffee-push-v3], seeds: [0]}
  r2-3demos: {method: r2, demo_episodes: 3, tasks: [metaworld/coffee-push-v3], seeds: [0]}
  ibrl-rel-3demos: {method: ibrl, demo_episodes: 3, env.relative_features: true, tasks: [metaworld/coffee-push-v3], seeds: [0]}
  ibrl-rel-bc20k-3demos: {method: ibrl, bc_updates: 20000, demo_episodes: 3, env.relative_features: true, tasks: [metaworld/assembly-v3, metaworld/box-close-v3], seeds: [0]}
  # a conservative critic term, and STIR²'s BC weight
  r2-rel-ln-cql1-3demos: {method: r2, cql_weight: 1, critic_layer_norm: true, demo_episodes: 3, env.relative_features: true, seeds: {metaworld/assembly-v3: [0, 1, 2], metaworld/coffee-push-v3: [0]}}
  r2-rel-ln-cql0.3-3demos: {method: r2, cql_weight: 0.3, critic_layer_norm: true, demo_episodes: 3, env.relative_features: true, tasks: [metaworld/assembly-v3], seeds: [0]}
  r2-rel-ln-cql5-3demos: {method: r2, cql_weight: 5, critic_layer_norm: true, demo_episodes: 3, env.relative_features: true, tasks: [metaworld/assembly-v3], seeds: [0]}
  stir2-rel-cql1-3demos: {method: stir2, cql_weight: 1, demo_episodes: 3, env.relative_features: true, tasks: [metaworld/assembly-v3], seeds: [0]}
  stir2-rel-bc8-3demos: {method: stir2, demo_episodes: 3, env.relative_features: true, lambda_bc: 8}
  stir2-rel-bc0.5-3demos: {method: stir2, demo_episodes: 3, env.relative_features: true, lambda_bc: 0.5, seeds: [0]}
  # 100k steps
  stir2-rel-3demos-100k: {method: stir2, demo_episodes: 3, env.relative_features: true, steps: 100000, tasks: [metaworld/assembly-v3], seeds: [0]}
  bconly-rel-3demos-100k: {method: bconly, demo_episodes: 3, env.relative_features: true, steps: 100000, tasks: [metaworld/assembly-v3], seeds: [0]}
  # 10 demos
  bconly-10demos: {method: bconly, demo_episodes: 10}
  bconly-rel-10demos: {method: bconly, demo_episodes: 10, env.relative_features: true}
  stir2-rel-10demos: {method: stir2, demo_episodes: 10, env.relative_features: true}
  rlpd-rel-10demos: {method: rlpd, demo_episodes: 10, env.relative_features: true}
  r2-rel-ln-10demos: {method: r2, critic_layer_norm: true, demo_episodes: 10, env.relative_features: true}
  stir2-10demos: {method: stir2, demo_episodes: 10, tasks: [metaworld/coffee-push-v3], seeds: [0]}

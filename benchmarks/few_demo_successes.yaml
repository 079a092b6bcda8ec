# The few-demo tasks (IBRL's and MoDem's Meta-World set) with 3 expert episodes, each method's online
# successes also written into its demo store (success_store: 2000 transitions, the oldest online
# episodes evicted first, never the demos), beside the few_demo.yaml rows it extends
# (stir2-rel-3demos, r2-rel-ln-3demos: same settings, the option added). The datasets are built,
# not shipped: bash datasets/hard_task_datasets.sh. One run at a time (2 cores, shared):
#   r2wrap bench run benchmarks/few_demo_successes.yaml --jobs 1 --out runs/few-demo-successes \
#     --csv studies/few-demo-successes/results.csv
#   -ss2000  success_store 2000     -rel  the goal-relative features     -ln  a LayerNorm critic
name: few-demo-successes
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
  stir2-rel-ss2000-3demos: {method: stir2, demo_episodes: 3, env.relative_features: true, success_store: 2000}
  r2-rel-ln-ss2000-3demos: {method: r2, critic_layer_norm: true, demo_episodes: 3, env.relative_features: true, success_store: 2000}
  bc-rel-ss2000-3demos: {method: bc, demo_episodes: 3, env.relative_features: true, success_store: 2000}

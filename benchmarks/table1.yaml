# The paper's Table 1 grid at its budgets (Bujalance & Moutarde 2023): four Meta-World tasks at the
# paper's budgets (the largest "iterations to converge" of each row: reach 25k, button-press 25k,
# drawer-close 15k, sweep-into 50k steps) and the four RLBench tasks rebuilt in PyBullet at 15k steps,
# every comparison learner on the paper's settings (recipe: paper), 3 seeds, 50 deterministic
# evaluation episodes every 2500 steps, the 100 shipped expert demos (none for sac).
#
# The PyBullet rows run at 15k steps, not the paper's 70k-300k: on 2 cores those budgets take 15-60
# minutes a run (27-108 hours for the 108 runs), and the PyBullet tasks are shorter than RLBench's
# (the experts succeed in 12-41 of 100 steps); 15k is the Meta-World drawer-close budget.
#
#   r2wrap bench run benchmarks/table1.yaml --out runs/table1 --csv benchmarks/results/table1/results.csv
#   r2wrap bench run benchmarks/table1.yaml --executor ray --address auto --out /shared/runs/table1
#   python -m r2wrap.bench.pages           # the tables, pages and figures from results.csv
# Run folders: <task folder>/<method>-seed<seed> (reach-v3/r2-seed0), as results.csv names them.
# The probe rows: table1_probes.yaml; the few-demo tasks: few_demo.yaml.
# 8 tasks x 10 methods x 3 seeds = 240 runs.
name: table1
tasks:
  metaworld/reach-v3: {steps: 25000, folder: reach-v3}
  metaworld/button-press-v3: {steps: 25000, folder: button-press-v3}
  metaworld/drawer-close-v3: {steps: 15000, folder: drawer-close-v3}
  metaworld/sweep-into-v3: {steps: 50000, folder: sweep-into-v3}
  pybullet/reach-target-v0: {steps: 15000, folder: pybullet-reach-target-v0}
  pybullet/push-button-v0: {steps: 15000, folder: pybullet-push-button-v0}
  pybullet/flip-switch-v0: {steps: 15000, folder: pybullet-flip-switch-v0}
  pybullet/slide-block-v0: {steps: 15000, folder: pybullet-slide-block-v0}
methods: [bconly, sac, demo, bc, fd, sail, r2, stir2, rlpd, ibrl]
seeds: [0, 1, 2]
recipe: paper             # the authors' settings: raw observations, no LayerNorm critic
demos: auto               # each task's shipped expert dataset; sac learns without
eval_every: 2500
eval_episodes: 50
checkpoint_every: 2500

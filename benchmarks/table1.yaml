# The paper's Table 1 grid at its budgets (Bujalance & Moutarde 2023): four Meta-World tasks and the
# four RLBench tasks rebuilt in PyBullet (15k steps, not the paper's 70k-300k: see
# benchmarks/table1.py's PYBULLET_BUDGETS), every comparison learner, 3 seeds, 50 deterministic
# evaluation episodes every 2500 steps. The budgets are benchmarks/table1.py's (a test checks).
#   r2wrap bench run benchmarks/table1.yaml --out runs/table1          (local pool, one job per core)
#   r2wrap bench run benchmarks/table1.yaml --executor ray --address auto --out /shared/runs/table1
#   r2wrap bench report runs/table1 --baseline sac
# 8 tasks x 10 methods x 3 seeds = 240 runs.
name: table1
tasks:
  metaworld/reach-v3: {steps: 25000}
  metaworld/button-press-v3: {steps: 25000}
  metaworld/drawer-close-v3: {steps: 15000}
  metaworld/sweep-into-v3: {steps: 50000}
  pybullet/reach-target-v0: {steps: 15000}
  pybullet/push-button-v0: {steps: 15000}
  pybullet/flip-switch-v0: {steps: 15000}
  pybullet/slide-block-v0: {steps: 15000}
methods: [r2, demo, bc, fd, sail, stir2, bconly, sac, rlpd, ibrl]
seeds: [0, 1, 2]
demos: auto               # each task's shipped expert dataset; sac learns without
eval_every: 2500
eval_episodes: 50
checkpoint_every: 2500

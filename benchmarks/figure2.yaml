# The paper's Figure 2: environment steps to reach a success rate of .5 and .9 with SAC-R² on
# button-press-v3, against the horizon L (b at the bound of eq. (1) for each L) and against the
# bonus b in multiples of the bound at L = 5 (1.5x is above the bound: allow_above_bound).
#   r2wrap bench run benchmarks/figure2.yaml --jobs 1 --out runs/figure2
#   r2wrap bench report runs/figure2 --figure2 --csv benchmarks/results/figure2/results.csv
# 8 settings x 3 seeds = 24 runs (L = 5 at the bound is shared by both sweeps).
name: figure2
tasks: [metaworld/button-press-v3]
methods: [r2]
seeds: [0, 1, 2]
# A reduced budget, sized to fit 24 runs in about 75 minutes on one loaded core: measured 23:52 UTC,
# one evaluation episode costs ~0.4 s while the policy fails (150 steps), training ~110 steps/s,
# so 8000 steps + 9 evaluations x 30 episodes is ~3 minutes per run. 30 episodes resolve .5 and .9
# (a 95 % interval of about +-.1 at .9), not .90 from .95.
recipe: paper             # the authors' settings (the runs predate the recipes; they trained with these)
steps: 8000
demos: auto               # the shipped 100 scripted-expert episodes
eval_every: 1000
eval_episodes: 30
checkpoint_every: 2000
set:
  # the R2 buffer's schedule options as r2wrap.baselines builds them (adaptive, decay), plus leave to
  # exceed the bound: harmless below it, needed for bonus_scale 1.5
  replay_buffer_kwargs: {schedule_kwargs: {adaptive: true, decay: true, allow_above_bound: true}}
sweep:
  - {horizon: [1, 2, 5, 10, 20], bonus_scale: 1}
  - {horizon: 5, bonus_scale: [0.25, 0.5, 1, 1.5]}

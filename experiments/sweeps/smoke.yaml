# A 2 x 2 sweep at tiny budgets (about 2-3 minutes on 2 cores): the first thing to try.
#   tsrl sweep --spec experiments/sweeps/smoke.yaml --out out/sweeps/smoke --jobs 2
# It makes a synthetic Hangzhou, trains Stage I once per value of sim.K (the Stage II key
# reward.lambda_shape does not change Stage I, so cells share it), trains TSRL per cell and
# evaluates it next to SFG. The budgets are far too small for meaningful numbers; the studies
# are lambda_shape.yaml, k.yaml and regime.yaml (docs/running.md §10).
stages:
  city: {preset: hangzhou}
  train-low: {}
  train-high: {}
  eval: {baseline: SFG, uavs: 20, days: 2}
set:
  - low.train.total_steps=20000
  - low.train.val_days=2
  - low.train.val_seeds=1
  - high.train.total_steps=600
  - high.train.bc_decisions=500
  - high.train.bc_epochs=2
  - high.train.val_days=2
  - high.train.val_seeds=1
seeds: [0]
grid:
  sim.K: [3, 5]
  reward.lambda_shape: [1.0e-4, 2.0e-4]

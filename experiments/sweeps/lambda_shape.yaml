# The paper's λ_shape study: TSRL's dispatcher trained with each weight of the shaping reward
# (reward.lambda_shape, docs/model.md §12.1), evaluated next to SFG on the test days at 20 UAVs,
# both flying the learned velocity controller. The city folder and Stage I come from the
# command line, so one spec serves every city (experiments/scripts/studies.sh):
#   tsrl sweep --spec experiments/sweeps/lambda_shape.yaml --data out/table2/hangzhou/data \
#     --low out/table2/hangzhou/runs/low --out out/sweeps/lambda_shape-hangzhou --jobs 2
stages:
  train-high: {}
  eval: {baseline: SFG, speed: learned, uavs: 20}
seeds: [0, 1, 2]
grid:
  reward.lambda_shape: [1.0e-4, 2.0e-4, 5.0e-4, 1.0e-3]

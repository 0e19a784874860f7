# The paper's K study: micro steps per dispatcher decision (sim.K; a decision every K x 5 min),
# TSRL trained per K and evaluated next to SFG (which also decides every K steps) on the test
# days at 20 UAVs, both flying the learned velocity controller. Stage I comes from --low and is
# shared by every K (the controller flies legs; K only changes how often they are handed out).
#   tsrl sweep --spec experiments/sweeps/k.yaml --data out/table2/hangzhou/data \
#     --low out/table2/hangzhou/runs/low --out out/sweeps/k-hangzhou --jobs 2
stages:
  train-high: {}
  eval: {baseline: SFG, speed: learned, uavs: 20}
seeds: [0, 1, 2]
grid:
  sim.K: [1, 3, 5, 7, 10]

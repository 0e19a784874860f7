# Beyond the paper: where can dispatching win? Each cell is a world (its own synthetic city and
# its own Stage I controller, no Stage II training) in which SFG, DFG, Random, Rollout and
# Rollout (clairvoyant) dispatch under the cell's learned velocity controller on the test days.
# Rollout's Δ against SFG in a cell is what a fair planner (futures sampled from train days)
# wins by dispatching better there; the clairvoyant one's is what knowing the day's future could
# add (docs/methods.md §17). J/UB says how much of the upper bound any of them reaches.
#   tsrl sweep --spec experiments/sweeps/headroom.yaml --config hangzhou \
#     --out out/sweeps/headroom-hangzhou --jobs 2
stages:
  city: {preset: hangzhou}
  train-low: {}
  eval: {baseline: "SFG,DFG,Random,Rollout,Rollout-clairvoyant", speed: learned}
seeds: [0, 1, 2]
grid:
  uav.count: [5, 10, 20, 30]
  sensing.count: [20, 60, 150]
  weather.synthetic.mean_speed_ms: [3.5, 5.5]

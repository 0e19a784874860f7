# The headroom map at the smoke budget (TSRL_PAPER_BUDGET=smoke): two cells of
# experiments/sweeps/headroom.yaml, to check the chain in seconds. Not a result.
stages:
  city: {preset: hangzhou}
  train-low: {}
  eval: {baseline: "SFG,DFG,Random,Rollout,Rollout-clairvoyant", speed: learned}
seeds: [0]
grid:
  uav.count: [5, 20]
  sensing.count: [20]
  weather.synthetic.mean_speed_ms: [5.5]

# Beyond the paper: a sweep over the world itself. In which worlds do learned dispatch and
# learned speed pay off, and by how much? Each cell makes its own synthetic city (sensing tasks
# per day and the synthetic wind's mean speed at 100 m change the data), trains both stages and
# evaluates TSRL next to SFG and DFG, each at v_max and with the learned velocity controller.
# Add energy.k1 or more values to the grid for a finer map; every cell is independent.
#   tsrl sweep --spec experiments/sweeps/regime.yaml --out out/sweeps/regime --jobs 2
stages:
  city: {preset: hangzhou}
  train-low: {}
  train-high: {}
  eval: {baseline: "SFG,DFG", speed: "max,learned", uavs: 20}
seeds: [0, 1, 2]
grid:
  sensing.count: [20, 150]
  weather.synthetic.mean_speed_ms: [3.5, 5.5]

#!/usr/bin/python3
"""Table 2 as grouped bars: profit mean ± std per method and fleet size, one panel per city,
from one or more summary.csv files written by `tsrl eval`. A method flown over several training
runs (summary.csv's `runs`) is labelled with their count and gets a thick error bar of ± the
std of the runs' means (`train_std`); its Δ's '*' then comes from the two-level bootstrap."""

import tsrlplots as tp

COLUMNS = ["city", "method", "uavs", "profit_mean", "profit_std", "delta_vs_best_baseline",
           "delta_ci_low", "delta_ci_high"]


def main():
    parser = tp.parser(__doc__)
    parser.add_argument("summary", nargs="+", help="summary.csv of `tsrl eval`")
    parser.add_argument("--name", default="table2_profit", help="file name stem of the figure")
    args = parser.parse_args()
    rows = tp.read_tables(args.summary, COLUMNS)
    fig = tp.profit_bars(rows, "method", "delta_vs_best_baseline", "the best baseline")
    tp.save(fig, tp.output_dir(args, args.summary[0]), args.name)


if __name__ == "__main__":
    tp.run(main)

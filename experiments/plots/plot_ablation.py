#!/usr/bin/python3
"""The ablation as grouped bars: profit mean ± std of TSRL, w/o SD, w/o SR and w/o VS per fleet
size, one panel per city, from one or more ablation.csv files."""

import tsrlplots as tp

COLUMNS = ["city", "variant", "uavs", "profit_mean", "profit_std", "delta_vs_tsrl",
           "delta_ci_low", "delta_ci_high"]


def main():
    parser = tp.parser(__doc__)
    parser.add_argument("ablation", nargs="+", help="ablation.csv")
    parser.add_argument("--name", default="ablation", help="file name stem of the figure")
    args = parser.parse_args()
    rows = tp.read_tables(args.ablation, COLUMNS)
    fig = tp.profit_bars(rows, "variant", "delta_vs_tsrl", "TSRL")
    tp.save(fig, tp.output_dir(args, args.ablation[0]), args.name)


if __name__ == "__main__":
    tp.run(main)

#!/usr/bin/python3
"""Where the profit comes from: delivery profit, sensing profit and energy cost per method and
fleet size (mean ± std over the episodes of results.csv), one row of panels per component and
one column per city. J = delivery + sensing − energy."""

import statistics

import tsrlplots as tp

COMPONENTS = [
    ("delivery_profit", "delivery profit w_o·O"),
    ("sensing_profit", "sensing profit w_z·φ"),
    ("energy_cost", "energy cost w_e·E"),
]
COLUMNS = ["city", "method", "uavs"] + [column for column, _ in COMPONENTS]


def episode_values(rows):
    """(city, uavs, method, component) -> that component of every episode, in ×10⁴ cents."""
    values = {}
    for row in rows:
        for column, _ in COMPONENTS:
            key = (row["city"], row.count("uavs"), row["method"], column)
            values.setdefault(key, []).append(row.num(column) / tp.PROFIT_SCALE)
    return values


def main():
    parser = tp.parser(__doc__)
    parser.add_argument("results", nargs="+", help="results.csv of `tsrl eval`")
    parser.add_argument("--name", default="breakdown", help="file name stem of the figure")
    args = parser.parse_args()
    rows = tp.read_tables(args.results, COLUMNS)
    values = episode_values(rows)
    cities = tp.first_appearance(row["city"] for row in rows)
    methods = tp.first_appearance(row["method"] for row in rows)
    fig, axes = tp.panel_grid(len(COMPONENTS) * len(cities), rows=len(COMPONENTS),
                              width=max(4.8, 0.35 * len(methods) * 3 + 1.5), height=2.6)
    handles = {}
    for column_index, city in enumerate(cities):
        groups = tp.fleet_sizes([row for row in rows if row["city"] == city])
        for row_index, (column, label) in enumerate(COMPONENTS):
            ax = axes[row_index][column_index]

            def episodes(group, method):
                return values.get((city, group, method, column))

            handles.update(tp.grouped_bars(
                ax, groups, methods,
                lambda group, method: statistics.fmean(episodes(group, method))
                if episodes(group, method) else None,
                error=lambda group, method: statistics.pstdev(episodes(group, method))))
            ax.set_xticklabels([str(group) for group in groups])
            ax.set_title(f"{city}: {label}")
            ax.set_ylabel(tp.PROFIT_UNIT + "/day")
        ax.set_xlabel("fleet size (UAVs)")
    tp.legend_for(fig, handles, methods)
    fig.suptitle("profit components, mean ± std over days × seeds", fontsize=9)
    tp.save(fig, tp.output_dir(args, args.results[0]), args.name)


if __name__ == "__main__":
    tp.run(main)

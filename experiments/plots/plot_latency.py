#!/usr/bin/python3
"""Decision latency against fleet size, one line per method, one panel per city: from the
summary.csv of `tsrl eval` (Table 2's T column) or from runtime.csv (the paper's Table 3, TSRL
and w/o SD); both have the columns city, method, uavs, decision_ms."""

import tsrlplots as tp

COLUMNS = ["city", "method", "uavs", "decision_ms"]


def method_lines(rows, methods):
    lines = []
    for method in methods:
        points = sorted((row.count("uavs"), row.num("decision_ms"))
                        for row in rows if row["method"] == method)
        if points:
            xs, ys = zip(*points)
            lines.append(tp.Line(method, xs, ys))
    return lines


def main():
    parser = tp.parser(__doc__)
    parser.add_argument("table", nargs="+", help="summary.csv or runtime.csv")
    parser.add_argument("--name", default="latency", help="file name stem of the figure")
    parser.add_argument("--title", default="median time of one dispatcher decision "
                        "(observation build + choice, one thread)")
    args = parser.parse_args()
    rows = tp.read_tables(args.table, COLUMNS)
    cities = tp.first_appearance(row["city"] for row in rows)
    methods = tp.first_appearance(row["method"] for row in rows)
    times = [row.num("decision_ms") for row in rows]
    fig, axes = tp.panel_grid(len(cities))
    handles = {}
    for ax, city in zip(axes[0], cities):
        city_rows = [row for row in rows if row["city"] == city]
        handles.update(tp.line_panel(ax, method_lines(city_rows, methods), methods))
        ax.set_title(city)
        ax.set_xlabel("fleet size (UAVs)")
        ax.set_xticks(tp.fleet_sizes(rows))
        # learned dispatchers take 10-100 times as long as greedy ones: a log axis shows both
        tp.log_axis_if_wide(ax.set_yscale, times, ratio=10.0)
        scale_note = "" if ax.get_yscale() == "linear" else f", {ax.get_yscale()} scale"
        ax.set_ylabel(f"decision time (ms{scale_note})")
    tp.legend_for(fig, handles, methods)
    fig.suptitle(args.title, fontsize=9)
    tp.save(fig, tp.output_dir(args, args.table[0]), args.name)


if __name__ == "__main__":
    tp.run(main)

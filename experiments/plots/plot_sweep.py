#!/usr/bin/python3
"""Hyperparameter curves from a sweep.csv: x = one grid key, y = profit mean with its 95 %
interval (or the Δ against the best baseline with its 95 % paired interval), one line per
method and fleet size (and per value of the other grid keys), one panel per city."""

import tsrlplots as tp

COLUMNS = ["cell", "city", "method", "uavs", "profit_mean", "profit_std", "days", "seeds"]
DELTA_COLUMNS = ["delta_vs_best_baseline", "delta_ci_low", "delta_ci_high"]


def grid_keys(table):
    """The grid columns: every column between `cell` and `city` (docs: one per dotted key)."""
    keys = table.columns[table.columns.index("cell") + 1:table.columns.index("city")]
    if not keys:
        raise tp.InputError(f"{table.path}: no grid column between 'cell' and 'city'")
    return keys


def choose_x(table, requested):
    keys = grid_keys(table)
    if requested is None:
        if len(keys) > 1:
            raise tp.InputError(f"{table.path}: several grid keys ({', '.join(keys)}); "
                                "choose one with --x")
        return keys[0], []
    if requested not in keys:
        raise tp.InputError(f"{table.path}: missing column '{requested}' (grid keys: "
                            f"{', '.join(keys)})")
    return requested, [key for key in keys if key != requested]


def x_positions(rows, key):
    """value text -> x position: the number when every value is one, else the value's place in
    first-appearance order (categories)."""
    texts = tp.first_appearance(row[key] for row in rows)
    numbers = [tp.finite_number(text.strip()) for text in texts]
    if None in numbers:
        return {text: index for index, text in enumerate(texts)}
    return dict(zip(texts, numbers))


def grid_ticks(ax, positions):
    """One tick per grid value, labelled as the sweep wrote it; numbers spanning two decades get
    a log axis."""
    if all(isinstance(position, float) for position in positions.values()):
        tp.log_axis_if_wide(ax.set_xscale, list(positions.values()))
    ax.set_xticks(list(positions.values()), list(positions.keys()),
                  rotation=30 if len(positions) > 4 else 0)
    ax.minorticks_off()


def y_value(row, measure):
    """(y, low, high) of one cell, or None when the cell has no Δ (the best baseline)."""
    if measure == "profit":
        mean = row.num("profit_mean") / tp.PROFIT_SCALE
        half = tp.mean_interval_halfwidth(row.num("profit_std") / tp.PROFIT_SCALE,
                                          row.count("days") * row.count("seeds"))
        return (mean, mean, mean) if half is None else (mean, mean - half, mean + half)
    delta = row.optional_num("delta_vs_best_baseline")
    if delta is None:
        return None
    return 100 * delta, 100 * row.num("delta_ci_low"), 100 * row.num("delta_ci_high")


def line_label(row, other_keys):
    parts = [row["method"], f"{row.count('uavs')} UAVs"]
    parts += [f"{key.split('.')[-1]}={row[key]}" for key in other_keys]
    return ", ".join(parts)


def sweep_lines(rows, x_key, other_keys, positions, measure):
    points = {}
    for row in rows:
        value = y_value(row, measure)
        if value is not None:
            points.setdefault(line_label(row, other_keys), []).append(
                (positions[row[x_key]], *value))
    lines = []
    for label, line_points in points.items():
        xs, ys, lows, highs = zip(*sorted(line_points))
        lines.append(tp.Line(label, xs, ys, lows, highs))
    return lines


Y_LABELS = {
    "profit": f"profit J ({tp.PROFIT_UNIT}/day), mean ± 95 % interval",
    "delta": "Δ vs best baseline (%), ± 95 % paired interval",
}


def main():
    parser = tp.parser(__doc__)
    parser.add_argument("sweep", help="sweep.csv")
    parser.add_argument("--x", metavar="KEY", help="the grid key on the x axis (default: the "
                        "only one)")
    parser.add_argument("--y", choices=["profit", "delta"], default="profit",
                        help="profit mean (default) or the Δ against the best baseline")
    parser.add_argument("--name", default="sweep", help="file name stem of the figure")
    args = parser.parse_args()
    table = tp.read_table(args.sweep, COLUMNS + (DELTA_COLUMNS if args.y == "delta" else []))
    x_key, other_keys = choose_x(table, args.x)
    positions = x_positions(table.rows, x_key)
    cities = tp.first_appearance(row["city"] for row in table.rows)
    series = tp.first_appearance(line_label(row, other_keys) for row in table.rows)
    fig, axes = tp.panel_grid(len(cities))
    handles = {}
    for ax, city in zip(axes[0], cities):
        city_rows = [row for row in table.rows if row["city"] == city]
        handles.update(tp.line_panel(
            ax, sweep_lines(city_rows, x_key, other_keys, positions, args.y), series))
        grid_ticks(ax, positions)
        if args.y == "delta":
            ax.axhline(0, color="black", linewidth=0.8)
        ax.set_title(city)
        ax.set_xlabel(x_key)
        ax.set_ylabel(Y_LABELS[args.y])
    if not handles:
        raise tp.InputError(f"{args.sweep}: no row has a value to plot for --y {args.y}")
    tp.legend_for(fig, handles, series)
    tp.save(fig, tp.output_dir(args, args.sweep), f"{args.name}_{args.y}")


if __name__ == "__main__":
    tp.run(main)

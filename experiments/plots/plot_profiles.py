#!/usr/bin/python3
"""Performance profiles (Agarwal et al., NeurIPS 2021, as in rliable) from one or more
results.csv of `tsrl eval`: one panel per city × fleet size, and in it for every method the
fraction of its episodes whose profit J exceeds τ, as a step curve over τ (a survival function).
A method flown over several training runs (`train_seed`) pools the episodes of all its runs,
each run weighted equally, and gets a band (when at most six methods have one): the 2.5–97.5 %
quantiles of a bootstrap over its runs, from a fixed seed, so the figure is the same on every
call."""

import numpy as np

import tsrlplots as tp

COLUMNS = ["city", "method", "uavs", "profit"]
BOOTSTRAP_REPS = 2000  # as stats.bootstrap_reps
BOOTSTRAP_SEED = 0
MAX_BANDS = 6  # more overlapping bands hide the curves; --method picks the ones to compare


def cell_runs(rows):
    """(city, uavs) -> {method: [one array of profits (×10⁴ cents) per training run]}. Runs are
    told apart by `train_seed`; a heuristic (empty train_seed) or a results.csv written before
    that column is one run."""
    cells = {}
    for row in rows:
        runs = cells.setdefault((row["city"], row.count("uavs")), {}).setdefault(
            row["method"], {})
        runs.setdefault(row.get("train_seed", "").strip(), []).append(
            row.num("profit") / tp.PROFIT_SCALE)
    return {cell: {method: [np.array(run) for run in runs.values()]
                   for method, runs in methods.items()} for cell, methods in cells.items()}


def run_profiles(runs, taus):
    """One row per run: the share of that run's episodes with profit > τ, for each τ."""
    taus = np.asarray(taus, dtype=float)
    return np.array([(run[:, None] > taus[None, :]).mean(axis=0) for run in runs])


def profile(runs, taus):
    """The profile at each τ: the runs' shares averaged, so that every run counts the same
    however many episodes it played."""
    return run_profiles(runs, taus).mean(axis=0)


def fraction_above(runs, tau):
    return float(profile(runs, [tau])[0])


def bootstrap_band(runs, taus):
    """(low, high): the 2.5 and 97.5 % quantiles of the profile when the runs are drawn with
    replacement; None for one run, where there is nothing to resample. Each method draws from
    its own generator, so its band does not depend on which other methods are plotted."""
    if len(runs) < 2:
        return None
    per_run = run_profiles(runs, taus)
    rng = np.random.default_rng(BOOTSTRAP_SEED)
    draws = rng.integers(0, len(runs), size=(BOOTSTRAP_REPS, len(runs)))
    # how often each repetition drew each run, so that the means are one matrix product
    weights = (draws[:, :, None] == np.arange(len(runs))).sum(axis=1) / len(runs)
    means = weights @ per_run
    return np.quantile(means, 0.025, axis=0), np.quantile(means, 0.975, axis=0)


def tau_grid(methods):
    """Every profit of the panel, with a point below and above them all: between two of these
    no profile changes, so a 'post' step through them is exact."""
    values = np.unique(np.concatenate([run for runs in methods.values() for run in runs]))
    pad = max(0.02 * (values[-1] - values[0]), 1e-3 * max(abs(values[-1]), 1.0))
    return np.concatenate([[values[0] - pad], values, [values[-1] + pad]])


def draw_panel(ax, methods, series, bands):
    """The step curves (and with `bands` those of the methods over several runs) of one city ×
    fleet size; returns {method: handle}."""
    taus = tau_grid(methods)
    handles = {}
    for method, runs in methods.items():
        style = tp.series_style(series.index(method))
        band = bootstrap_band(runs, taus) if bands else None
        if band is not None:
            ax.fill_between(taus, *band, step="post", color=style["color"], alpha=0.18,
                            linewidth=0)
        handles[method], = ax.step(taus, profile(runs, taus), where="post",
                                   color=style["color"], linestyle=style["linestyle"],
                                   marker=style["marker"], markersize=3.5,
                                   markevery=max(1, len(taus) // 8), linewidth=1.2,
                                   label=method)
    ax.set_ylim(-0.02, 1.02)
    return handles


def select(rows, methods, paths):
    if not methods:
        return rows
    present = set(row["method"] for row in rows)
    for method in methods:
        if method not in present:
            raise tp.InputError(f"{', '.join(paths)}: no method '{method}' (it has "
                                f"{', '.join(tp.first_appearance(row['method'] for row in rows))})")
    return [row for row in rows if row["method"] in methods]


def profiles_figure(rows):
    """The figure: a row of panels per city, one per fleet size."""
    cells = cell_runs(rows)
    cities = tp.first_appearance(row["city"] for row in rows)
    series = tp.first_appearance(row["method"] for row in rows)
    fleets = {city: sorted(uavs for cell_city, uavs in cells if cell_city == city)
              for city in cities}
    columns = max(len(sizes) for sizes in fleets.values())
    fig, axes = tp.panel_grid(len(cities) * columns, width=3.8, height=3.0, rows=len(cities))
    banded = {method for methods in cells.values() for method, runs in methods.items()
              if len(runs) > 1}
    bands = len(banded) <= MAX_BANDS
    handles = {}
    for row_axes, city in zip(axes, cities):
        for ax in row_axes[len(fleets[city]):]:
            ax.set_visible(False)
        for ax, uavs in zip(row_axes, fleets[city]):
            handles.update(draw_panel(ax, cells[(city, uavs)], series, bands))
            ax.set_title(f"{city}, {uavs} UAVs")
            ax.set_xlabel(f"τ: profit J ({tp.PROFIT_UNIT}/day)")
            ax.set_ylabel("fraction of episodes with J > τ")
    labels = {method: tp.runs_label(method, [len(methods[method]) for methods in cells.values()
                                             if method in methods]) for method in series}
    tp.legend_for(fig, handles, series, labels)
    band_note = ("its band the 95 % bootstrap interval over its runs" if bands else
                 f"bands left out for more than {MAX_BANDS} such methods (choose with --method)")
    fig.suptitle("performance profiles over days × seeds; a method over several training runs "
                 f"pools them, each run weighted equally,\n{band_note}", fontsize=8)
    return fig


def main():
    parser = tp.parser(__doc__)
    parser.add_argument("results", nargs="+", help="results.csv of `tsrl eval`")
    parser.add_argument("--method", action="append", help="draw only this method (repeatable; "
                        "default: every method)")
    parser.add_argument("--name", default="profiles", help="file name stem of the figure")
    args = parser.parse_args()
    rows = select(tp.read_tables(args.results, COLUMNS), args.method, args.results)
    if not rows:
        raise tp.InputError(f"{', '.join(args.results)}: no episodes")
    tp.save(profiles_figure(rows), tp.output_dir(args, args.results[0]), args.name)


if __name__ == "__main__":
    tp.run(main)

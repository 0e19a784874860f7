"""Shared pieces of the tsrl figure scripts: reading tsrl's CSVs (docs/formats.md), error
reporting, styles that survive greyscale printing, and writing every figure as PDF + PNG."""

import argparse
import csv
import math
import os
import re
import sys

import matplotlib

matplotlib.use("Agg")  # files only, no display
import matplotlib.pyplot as plt  # noqa: E402  (must follow the backend choice)
from matplotlib import transforms  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

PROFIT_SCALE = 1e4  # the tables print money in ×10⁴ cents
PROFIT_UNIT = "×10⁴ cents"
SPREAD_WIDTH = 2.6  # points: the between-run error bar, thick enough to tell from the other

# Okabe-Ito colours (colour-blind safe; light grey instead of its black, on which a black hatch
# would vanish) and four of Paul Tol's, so that Table 2's twelve methods get twelve colours;
# with hatches, markers and dashes of other cycle lengths, so that every series still differs
# from its neighbours when printed in grey.
COLOURS = ["#0072B2", "#E69F00", "#009E73", "#CC79A7", "#56B4E9", "#D55E00", "#F0E442",
           "#BBBBBB", "#882255", "#44AA99", "#999933", "#332288"]
HATCHES = ["", "///", "...", "xxx", "\\\\\\", "+++", "ooo"]
MARKERS = ["o", "s", "^", "D", "v", "P", "X", "*", "<", ">"]
DASHES = ["-", "--", ":", "-.", (0, (5, 1)), (0, (3, 1, 1, 1, 1, 1))]

plt.rcParams.update({
    "font.size": 9,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "hatch.linewidth": 0.6,
    "savefig.dpi": 150,
    "pdf.fonttype": 42,  # embed TrueType so the PDF text stays editable and searchable
    # Names come from the files ('$\frac{$' as a method was a mathtext traceback): every text is
    # drawn as it is, and the figures write their symbols in Unicode (τ, ×10⁴).
    "text.parse_math": False,
})


class InputError(Exception):
    """A problem with an input file; reported as `prog: error: ...` with exit code 2."""


# A number as tsrl writes it (docs/formats.md §1); float() would also take 'nan', 'inf' and
# '1_000', none of which a bar or a line can be drawn from.
DECIMAL = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
WHOLE = re.compile(r"0|-?[1-9][0-9]*")  # a count as tsrl writes it: not '20.0', '20.5' or '020'


def finite_number(text):
    """text as a float when it is a decimal number with a finite value, else None."""
    if not DECIMAL.fullmatch(text):
        return None
    value = float(text)
    return value if math.isfinite(value) else None


def whole_number(text):
    """text as an int when it is a count as tsrl writes it, else None."""
    return int(text) if WHOLE.fullmatch(text) else None


class Row(dict):
    """One CSV row (column -> text) that remembers where it came from, for error messages."""

    def __init__(self, values, path, line):
        super().__init__(values)
        self.path = path
        self.line = line

    def num(self, column):
        return self.filled(column, self.optional_num(column))

    def optional_num(self, column):
        """The column as a finite float, or None when the field is empty."""
        return self.parsed(column, finite_number, "finite number")

    def count(self, column):
        return self.filled(column, self.optional_count(column))

    def optional_count(self, column):
        """The column as an int (a fleet size, a seed, a UAV), or None when the field is
        empty."""
        return self.parsed(column, whole_number, "whole number")

    def parsed(self, column, parse, kind):
        text = self[column].strip()
        if text == "":
            return None
        value = parse(text)
        if value is None:
            raise InputError(f"{self.path}:{self.line}: column '{column}': not a {kind}: "
                             f"'{text}'")
        return value

    def filled(self, column, value):
        if value is None:
            raise InputError(f"{self.path}:{self.line}: column '{column}' is empty")
        return value


class Table:
    """A CSV file read by header name, as tsrl writes them (docs/formats.md §1)."""

    def __init__(self, path, columns, rows):
        self.path = path
        self.columns = columns
        self.rows = rows


def read_table(path, required, empty_ok=False):
    """Reads path whole, checking that every column in `required` is in its header and, unless
    empty_ok, that it has a row (there is no figure of none)."""
    columns, rows = open_rows(path, required)
    table = Table(path, columns, list(rows))
    if not table.rows and not empty_ok:
        raise InputError(f"{path}: no rows, only a header")
    return table


def open_rows(path, required):
    """(header, iterator over the Rows) of path, read lazily so that traces of hundreds of
    thousands of rows need not fit in memory; the header is checked at once."""
    if not os.path.isfile(path):
        raise InputError(f"{path}: no such file")
    # utf-8-sig drops a BOM; newline="" lets the csv module handle CRLF and quoting.
    handle = open(path, newline="", encoding="utf-8-sig")
    try:
        lines = csv_lines(handle, path)
        header = [name.strip() for name in next(lines, (0, []))[1]]
        check_header(path, header, required)
    except InputError:
        handle.close()
        raise
    return header, rows_of(lines, handle, header, path)


def csv_lines(handle, path):
    """(line number, fields) for each record of an open CSV file; text that is not UTF-8 and
    what the csv module cannot parse (a NUL byte) as InputErrors naming the file."""
    reader = csv.reader(handle)
    try:
        for fields in reader:
            yield reader.line_num, fields
    except UnicodeDecodeError:
        raise InputError(f"{path}: not UTF-8 text") from None
    except csv.Error as error:
        raise InputError(f"{path}:{reader.line_num}: {error}") from None


def check_header(path, header, required):
    if not header:
        raise InputError(f"{path}: empty file (no header line)")
    for column in required:
        if column not in header:
            raise InputError(f"{path}: missing column '{column}'")
    twice = next((column for column in header if header.count(column) > 1), None)
    if twice is not None:
        raise InputError(f"{path}: the header names column '{twice}' twice")


def rows_of(lines, handle, header, path):
    with handle:
        for line, fields in lines:
            if not any(field.strip() for field in fields):
                continue
            if len(fields) != len(header):
                raise InputError(f"{path}:{line}: {len(fields)} fields, the header "
                                 f"has {len(header)}")
            yield Row(zip(header, fields), path, line)


def read_tables(paths, required):
    """All rows of several files with the same columns, in file order."""
    rows = []
    for path in paths:
        rows.extend(read_table(path, required).rows)
    return rows


def first_appearance(values):
    """The distinct values in the order they first appear (how tsrl orders its tables)."""
    return list(dict.fromkeys(values))


def series_style(index):
    return {
        "color": COLOURS[index % len(COLOURS)],
        "hatch": HATCHES[index % len(HATCHES)],
        "marker": MARKERS[index % len(MARKERS)],
        "linestyle": DASHES[index % len(DASHES)],
    }


def parser(description):
    """An argument parser with the options every script shares."""
    result = argparse.ArgumentParser(description=description)
    result.add_argument("--out", metavar="DIR",
                        help="folder for the figures (default: next to the first input)")
    return result


def output_dir(args, first_input):
    return args.out if args.out else os.path.dirname(os.path.abspath(first_input))


def save(fig, folder, name):
    """Writes folder/name.pdf and folder/name.png and says so on stdout."""
    os.makedirs(folder, exist_ok=True)
    for extension in ("pdf", "png"):
        path = os.path.join(folder, f"{name}.{extension}")
        fig.savefig(path, bbox_inches="tight")
        print(f"wrote {path}")
    plt.close(fig)


def run(main):
    """Runs main(), turning an InputError into `prog: error: message` and exit code 2."""
    try:
        main()
    except InputError as error:
        prog = os.path.basename(sys.argv[0])
        print(f"{prog}: error: {error}", file=sys.stderr)
        sys.exit(2)


def panel_grid(count, width=4.8, height=3.4, rows=1):
    """A figure with `count` panels side by side (per row), always as a 2-D array of axes."""
    columns = math.ceil(count / rows)
    fig, axes = plt.subplots(rows, columns, figsize=(width * columns, height * rows),
                             squeeze=False, layout="constrained")
    return fig, axes


def legend_below(fig, handles, labels):
    """One legend for the whole figure, under the panels (bbox_inches='tight' keeps it in)."""
    fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.0),
               ncol=min(len(labels), 6), frameon=False)


class Line:
    """One series of a line panel: points (xs, ys) and, optionally, an interval (lows, highs)."""

    def __init__(self, label, xs, ys, lows=None, highs=None):
        self.label, self.xs, self.ys, self.lows, self.highs = label, xs, ys, lows, highs


def line_panel(ax, lines, series, sparse_markers=False):
    """Draws each Line as a marked line, styled by the label's place in `series` so a series
    looks the same in every panel. Intervals are capped error bars, each series nudged a few
    points sideways so that overlapping intervals stay apart; sparse_markers marks only every
    tenth of a long line. Returns {label: handle}."""
    handles = {}
    for index, line in enumerate(lines):
        style = series_style(series.index(line.label))
        errors, transform = None, ax.transData
        if line.lows is not None:
            errors = [[y - low for y, low in zip(line.ys, line.lows)],
                      [high - y for y, high in zip(line.ys, line.highs)]]
            transform = transforms.offset_copy(ax.transData, fig=ax.figure, units="points",
                                               x=2.5 * (index - (len(lines) - 1) / 2))
        handles[line.label] = ax.errorbar(
            line.xs, line.ys, yerr=errors, transform=transform, color=style["color"],
            marker=style["marker"], linestyle=style["linestyle"], markersize=4, capsize=2,
            markevery=max(1, len(line.xs) // 10) if sparse_markers else None,
            elinewidth=0.7, label=line.label)
    return handles


def legend_for(fig, handles, series, labels=None, extra=()):
    """legend_below for the series that were drawn, in the order of `series`, each named by
    labels[name] when given; `extra` appends (handle, label) pairs (keys to marks)."""
    drawn = [name for name in series if name in handles]
    legend_below(fig, [handles[name] for name in drawn] + [handle for handle, _ in extra],
                 [labels.get(name, name) if labels else name for name in drawn]
                 + [label for _, label in extra])


def grouped_bars(ax, groups, series, value, error=None, note=None, spread=None):
    """Bars for every series inside every group; value(group, series) gives the height (None =
    no bar), error() an optional symmetric error bar, note() an optional text written upwards
    inside the bar from its base (bars start at 0, so there is room there for any height),
    spread() an optional second, thick and capless error bar (None = none on that bar).
    A series keeps its style (by its place in `series`) in every panel; returns {name: handle}
    for the series that got a bar."""
    width = 0.8 / len(series)
    handles = {}
    for index, name in enumerate(series):
        style = series_style(index)
        bars = [(position - 0.4 + width * (index + 0.5), value(group, name),
                 (error(group, name) if error else None) or 0.0,
                 note(group, name) if note else None,
                 spread(group, name) if spread else None)
                for position, group in enumerate(groups) if value(group, name) is not None]
        if not bars:
            continue
        positions, heights, errors, _, _ = zip(*bars)
        handles[name] = ax.bar(positions, heights, width, yerr=errors if error else None,
                               color=style["color"], hatch=style["hatch"], edgecolor="black",
                               linewidth=0.5, error_kw={"elinewidth": 0.7, "capsize": 1.5})
        thick = [(position, height, half) for position, height, _, _, half in bars
                 if half is not None]
        if thick:
            ax.errorbar(*zip(*thick), fmt="none", ecolor="black", elinewidth=SPREAD_WIDTH,
                        capsize=0)
        for position, _, _, text, _ in bars:
            if text:
                ax.annotate(text, (position, 0), xytext=(0, 3), textcoords="offset points",
                            ha="center", va="bottom", rotation=90, fontsize=7,
                            bbox={"boxstyle": "square,pad=0.1", "facecolor": "white",
                                  "edgecolor": "none", "alpha": 0.85})
    ax.set_xticks(range(len(groups)))
    ax.grid(axis="x", visible=False)
    return handles


def fleet_sizes(rows):
    return sorted({row.count("uavs") for row in rows})


def delta_note(row, delta_column, with_value):
    """'*' when the Δ's 95 % paired interval excludes 0; with_value, the Δ in percent before
    it (e.g. '-1.2 %*'); None when the row has no Δ (the reference itself)."""
    delta = row.optional_num(delta_column)
    if delta is None:
        return None
    low, high = row.optional_num("delta_ci_low"), row.optional_num("delta_ci_high")
    star = "*" if low is not None and high is not None and (low > 0 or high < 0) else ""
    return f"{100 * delta:+.1f} %{star}" if with_value else star or None


def run_count(row):
    """The training runs a summary row aggregates (docs/formats.md §6.2 `runs`); 1 for a file
    written before that column, which was always one run per method."""
    return (row.optional_count("runs") or 1) if "runs" in row else 1


def runs_label(name, counts):
    """'TSRL (3 runs)' for a series over several training runs ('2–3 runs' when its rows
    differ), else the name alone, as in the files without a `runs` column."""
    low, high = min(counts), max(counts)
    if high <= 1:
        return name
    count = f"{high if low == high else f'{low}–{high}'} runs"
    # 'TSRL (scratch, 3 runs)' rather than 'TSRL (scratch) (3 runs)'
    return f"{name[:-1]}, {count})" if name.endswith(")") else f"{name} ({count})"


def between_runs(row):
    """The std of the training runs' means (`train_std`, ×10⁴ cents) of a row over several runs:
    how far another training seed moves the bar. None for one run (nothing to show)."""
    if run_count(row) < 2 or "train_std" not in row:
        return None
    std = row.optional_num("train_std")
    return None if std is None else std / PROFIT_SCALE


def profit_bars(rows, series_column, delta_column, reference):
    """Profit mean ± std per fleet size, one bar per `series_column` value, one panel per city;
    in each bar its Δ against `reference` (only a '*' for a significant one when there are too
    many bars for the numbers). A series over several training runs is labelled with their
    count and gets a thick bar of ± the std of the runs' means over its thin one: the thin one
    is the spread over episodes, the thick one what the training seed alone does. The Δ
    interval behind the '*' is already the two-level bootstrap there (docs/methods.md §16); it
    is relative to the reference, so it is no interval of the bar's own height."""
    cities = first_appearance(row["city"] for row in rows)
    series = first_appearance(row[series_column] for row in rows)
    labels = {name: runs_label(name, [run_count(row) for row in rows
                                      if row[series_column] == name]) for name in series}
    groups_in_all = len(fleet_sizes(rows))
    many = len(series) > 6
    # with many methods a panel gets wide, so the cities go under one another
    fig, axes = panel_grid(len(cities), width=max(4.8, 0.3 * len(series) * groups_in_all + 1.5),
                           rows=len(cities) if many else 1)
    handles = {}
    for ax, city in zip(axes.flat, cities):
        cell = {(row.count("uavs"), row[series_column]): row
                for row in rows if row["city"] == city}
        groups = fleet_sizes(cell.values())

        def value(group, name, column="profit_mean"):
            row = cell.get((group, name))
            return row.num(column) / PROFIT_SCALE if row else None

        def note(group, name):
            row = cell.get((group, name))
            return delta_note(row, delta_column, with_value=not many) if row else None

        def spread(group, name):
            row = cell.get((group, name))
            return between_runs(row) if row else None

        handles.update(grouped_bars(ax, groups, series, value, note=note, spread=spread,
                                    error=lambda group, name: value(group, name, "profit_std")))
        ax.set_xticklabels([str(group) for group in groups])
        ax.set_title(city)
        ax.set_xlabel("fleet size (UAVs)")
        ax.set_ylabel(f"profit J ({PROFIT_UNIT}/day)")
    several = any(run_count(row) > 1 for row in rows)
    extra = [(Line2D([], [], color="black", linewidth=SPREAD_WIDTH),
              "± std of the training runs' means")] if several else []
    legend_for(fig, handles, series, labels, extra)
    notes = (f"* = Δ vs {reference} whose 95 % paired interval excludes 0" if many else
             f"in each bar its Δ vs {reference}, * = 95 % paired interval excludes 0")
    if not several and not any(row.get("delta_interval") == "two-level-bootstrap"
                               for row in rows):
        fig.suptitle(f"mean ± std over days × seeds; {notes}", fontsize=8)
        return fig
    # runs or the bootstrap: say what each mark covers, the count being in the legend
    fig.suptitle(f"mean ± std over (runs ×) days × seeds; thick: ± std of the training runs' "
                 f"means (N runs in the legend)\n{notes} (a two-level bootstrap over runs, "
                 f"then episodes, where either side has several runs)", fontsize=8)
    return fig


def log_axis_if_wide(axis_setter, values, keep_nonpositive=True, ratio=100.0):
    """Puts an axis on a log scale when its positive values span `ratio` (two decades by
    default); symmetric-log when zero or negatives are among them and should stay visible
    (keep_nonpositive), else those points are left out."""
    if not use_log_scale(values, ratio):
        return
    if min(values) > 0 or not keep_nonpositive:
        axis_setter("log")
    else:
        axis_setter("symlog", linthresh=min(value for value in values if value > 0))


def use_log_scale(values, ratio=100.0):
    """True when the positive values span at least `ratio`, so a linear axis would flatten the
    small ones against zero."""
    positive = [value for value in values if value is not None and value > 0]
    return len(positive) > 1 and max(positive) / min(positive) >= ratio


# Two-sided 97.5 % quantiles of Student's t for 1-30 degrees of freedom (the sweeps run few
# episodes per cell, where the normal 1.96 would be too narrow).
T_975 = [12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179,
         2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064,
         2.060, 2.056, 2.052, 2.048, 2.045, 2.042]


def t_975(degrees):
    if degrees <= len(T_975):
        return T_975[degrees - 1]
    z = 1.959964  # above 30 the Cornish-Fisher expansion is within 0.1 % of the exact value
    return (z + (z ** 3 + z) / (4 * degrees)
            + (5 * z ** 5 + 16 * z ** 3 + 3 * z) / (96 * degrees ** 2))


def mean_interval_halfwidth(population_std, episodes):
    """Half-width of the 95 % t interval of a mean, from tsrl's population std over `episodes`
    (days × seeds); None for a single episode."""
    if episodes < 2:
        return None
    sample_std = population_std * math.sqrt(episodes / (episodes - 1))
    return t_975(episodes - 1) * sample_std / math.sqrt(episodes)

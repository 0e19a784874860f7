#!/usr/bin/python3
"""Training curves from the curve.csv of `tsrl train-low` (Stage I) or `tsrl train-high`
(Stage II): one figure per run with the panels its file has among episode return, profit,
entropy, explained variance and approximate KL, and with several runs also an overlay of all of
them. Thin lines are the rows, thick ones a moving average.

With --diagnostics, each run also gets <name>_diagnostics: the columns PPO users read to tell a
learning run from a drifting one (docs/formats.md §8.3) that its curve.csv has and filled: the
gradient norm, the advantages' spread, the learning rate, the epochs run, the gradient cosine of
two halves, the KL to the clone, and for train-high the hold rate and the agreement with SFG.

With --runs DIR, a method's training over seeds (DIR/seed-<s>/curve.csv, as table2.sh and
paper.sh write them with TSRL_TRAIN_SEEDS): the mean over the seeds of their moving averages
with a min–max band, and with --scratch DIR the same method trained from scratch beside it in
each panel. A DIR holding one curve.csv and no --scratch is drawn as one run, as above."""

import os
import re
import sys

import numpy as np

import tsrlplots as tp


class Panel:
    def __init__(self, column, label, scale=1.0, log_if_wide=False, optional=False):
        self.column, self.label, self.scale = column, label, scale
        self.log_if_wide = log_if_wide
        # an empty field is "not measured" (ppo.measure_snr off, no anchor): left out
        self.optional = optional


PANELS = [
    Panel("episode_return", "episode return (raw reward, cents)"),
    Panel("profit", f"profit J per finished day ({tp.PROFIT_UNIT})", tp.PROFIT_SCALE),
    Panel("entropy", "policy entropy (nats)"),
    Panel("explained_var", "explained variance of the critic"),
    # runaway updates can sit orders of magnitude above the usual 1e-3..1e-2, and a zero
    # (an annealed-away learning rate) is no information on a log axis
    Panel("approx_kl", "approximate KL per update (nats)", log_if_wide=True),
]
DIAGNOSTIC_PANELS = [
    Panel("grad_norm", "gradient norm before clipping", log_if_wide=True),
    Panel("adv_std", "advantages' std before normalising", log_if_wide=True),
    Panel("lr", "learning rate"),
    Panel("epochs", "epochs run (ppo.target_kl)"),
    Panel("grad_cosine", "gradient cosine of two halves", optional=True),
    Panel("kl_anchor", "KL to the clone (nats)", optional=True),
    Panel("null_rate", "share of decisions that hold"),
    Panel("sfg_agreement", "share SFG would make too"),
]
# Stage II writes 0 in these when no day finished since the previous row: not a measurement.
ZERO_MEANS_NONE = {"episode_return", "profit"}


class Curve:
    """The panels one curve.csv has, as (steps, values) per column."""

    def __init__(self, path, label):
        # empty_ok: a run that has not logged its first update yet is an empty figure
        table = tp.read_table(path, ["step"], empty_ok=True)
        self.path, self.label = path, label
        self.stage_two = "profit" in table.columns  # only train-high writes profit
        self.panels = [panel for panel in PANELS if panel.column in table.columns]
        if not self.panels:
            raise tp.InputError(f"{path}: missing column '{PANELS[0].column}' (it has none of "
                                f"{', '.join(panel.column for panel in PANELS)})")
        self.series = {panel.column: self.points(table.rows, panel) for panel in self.panels}
        self.diagnostic_panels = []
        for panel in DIAGNOSTIC_PANELS:
            if panel.column not in table.columns:
                continue
            points = self.points(table.rows, panel)
            if points.shape[1] > 0:
                self.diagnostic_panels.append(panel)
                self.series[panel.column] = points

    def points(self, rows, panel):
        if panel.optional:
            pairs = [(row.num("step"), value / panel.scale) for row in rows
                     if (value := row.optional_num(panel.column)) is not None]
            return np.array(pairs).reshape(-1, 2).T
        pairs = [(row.num("step"), row.num(panel.column) / panel.scale) for row in rows]
        if self.stage_two and panel.column in ZERO_MEANS_NONE:
            pairs = [(step, value) for step, value in pairs if value != 0]
        return np.array(pairs).reshape(-1, 2).T

    def x_label(self):
        return "decisions (Stage II)" if self.stage_two else "UAV transitions (Stage I)"


def moving_average(steps, values):
    """A centred moving average over ~1/30 of the rows, so the trend shows through PPO noise."""
    window = max(1, len(values) // 30)
    if window == 1:
        return steps, values
    kernel = np.ones(window) / window
    offset = (window - 1) // 2
    return steps[offset:offset + len(values) - window + 1], np.convolve(values, kernel, "valid")


def run_labels(paths):
    """Each run named by the part of its folder path that differs from the others' (a single
    run by its last three folders, e.g. hangzhou/runs/low)."""
    folders = [os.path.dirname(os.path.abspath(path)) for path in paths]
    if len(folders) == 1:
        return [os.path.join(*folders[0].split(os.sep)[-3:])]
    common = os.path.commonpath(folders)
    return [os.path.relpath(folder, os.path.dirname(common) if folder == common else common)
            for folder in folders]


def panel_axes(panels):
    fig, axes = tp.panel_grid(len(panels), width=4.0, height=2.9,
                              rows=1 if len(panels) <= 3 else 2)
    flat = list(axes.flat)
    for ax in flat[len(panels):]:
        ax.set_visible(False)
    return fig, dict(zip((panel.column for panel in panels), flat))


def label_panel(ax, panel, values, x_label):
    if panel.log_if_wide:
        tp.log_axis_if_wide(ax.set_yscale, list(values), keep_nonpositive=False)
    scale_note = "" if ax.get_yscale() == "linear" else f", {ax.get_yscale()} scale"
    ax.set_xlabel(x_label)
    ax.set_ylabel(panel.label + scale_note)


def draw_run(curve, panels=None, title="training curve"):
    panels = curve.panels if panels is None else panels
    fig, axes = panel_axes(panels)
    style = tp.series_style(0)
    for panel in panels:
        ax, (steps, values) = axes[panel.column], curve.series[panel.column]
        ax.plot(steps, values, color=style["color"], linewidth=0.5, alpha=0.35)
        ax.plot(*moving_average(steps, values), color=style["color"], linewidth=1.6)
        label_panel(ax, panel, values, curve.x_label())
    fig.suptitle(f"{title}: {curve.label} (thin: per update, thick: moving average)",
                 fontsize=9)
    return fig


def save_diagnostics(curve, folder, name):
    """The run's diagnostics figure, when its curve.csv has any of those columns."""
    if not curve.diagnostic_panels:
        print(f"{os.path.basename(sys.argv[0])}: note: {curve.path}: no diagnostics columns "
              "(a curve.csv from before they were written)", file=sys.stderr)
        return
    tp.save(draw_run(curve, curve.diagnostic_panels, "PPO diagnostics"), folder,
            f"{name}_diagnostics")


def draw_overlay(curves):
    panels = [panel for panel in PANELS if any(panel in curve.panels for curve in curves)]
    fig, axes = panel_axes(panels)
    labels = [curve.label for curve in curves]
    handles = {}
    for panel in panels:
        ax = axes[panel.column]
        lines = [tp.Line(curve.label, *moving_average(*curve.series[panel.column]))
                 for curve in curves if panel in curve.panels]
        handles.update(tp.line_panel(ax, lines, labels, sparse_markers=True))
        x_labels = {curve.x_label() for curve in curves}
        values = np.concatenate([curve.series[panel.column][1] for curve in curves
                                 if panel in curve.panels])
        label_panel(ax, panel, values,
                    x_labels.pop() if len(x_labels) == 1 else "step (transitions or decisions)")
    tp.legend_for(fig, handles, labels)
    fig.suptitle("training curves (moving averages)", fontsize=9)
    return fig


SEED_FOLDER = re.compile(r"seed-[0-9]+")
GRID_POINTS = 200  # common steps the seeds' curves are interpolated to


def seed_curves(folder):
    """The curve.csv files of one method's training in `folder`: its own (one run) or those of
    its seed-<s> folders in seed order. A seed folder without one (a run not started yet) is
    left out with a note, so a figure of the finished seeds can be drawn meanwhile."""
    if not os.path.isdir(folder):
        raise tp.InputError(f"{folder}: no such folder")
    own = os.path.join(folder, "curve.csv")
    seeds = sorted((name for name in os.listdir(folder) if SEED_FOLDER.fullmatch(name)
                    and os.path.isdir(os.path.join(folder, name))), key=lambda name: int(name[5:]))
    if seeds and os.path.isfile(own):
        raise tp.InputError(f"{folder}: holds both curve.csv and seed-<s> runs")
    if os.path.isfile(own):
        return [own]
    paths = []
    for name in seeds:
        path = os.path.join(folder, name, "curve.csv")
        if os.path.isfile(path):
            paths.append(path)
        else:
            print(f"{os.path.basename(sys.argv[0])}: note: {path}: no such file; that run is "
                  "left out", file=sys.stderr)
    if not paths:
        raise tp.InputError(f"{folder}: no curve.csv and no seed-<s>/curve.csv")
    return paths


class Runs:
    """One method's training runs (a seed each), cloned or from scratch, drawn as one line."""

    def __init__(self, folder, label):
        self.folder, self.label = folder, label
        self.curves = [Curve(path, label) for path in seed_curves(folder)]
        self.panels = [panel for panel in PANELS
                       if any(panel in curve.panels for curve in self.curves)]

    def band(self, column):
        """(steps, mean, low, high) over the runs' moving averages (low and high None for one
        run), or None when no run has a point in `column`. The seeds log at slightly different
        steps (Stage II counts decisions), so each is interpolated to common steps, over the
        range every run reached: beyond it a mean would be over fewer seeds than it says."""
        smooth = [moving_average(*curve.series[column]) for curve in self.curves
                  if any(panel.column == column for panel in curve.panels)]
        smooth = [(steps, values) for steps, values in smooth if len(steps) > 0]
        if not smooth:
            return None
        if len(smooth) == 1:
            return smooth[0][0], smooth[0][1], None, None
        first, last = max(steps[0] for steps, _ in smooth), min(steps[-1] for steps, _ in smooth)
        if first > last:
            raise tp.InputError(f"{self.folder}: the runs' '{column}' curves share no steps")
        grid = np.linspace(first, last, GRID_POINTS)
        stacked = np.array([np.interp(grid, steps, values) for steps, values in smooth])
        return grid, stacked.mean(axis=0), stacked.min(axis=0), stacked.max(axis=0)


def runs_name(runs, method, kind):
    count = len(runs.curves)
    return f"{method}{kind} ({count} run{'' if count == 1 else 's'})"


def draw_seeds(groups, label):
    """Each group's mean over seeds with its min–max band, groups in their own styles."""
    panels = [panel for panel in PANELS
              if any(panel in group.panels for group in groups.values())]
    fig, axes = panel_axes(panels)
    handles = {}
    for panel in panels:
        ax, values = axes[panel.column], []
        for index, (name, group) in enumerate(groups.items()):
            drawn = group.band(panel.column)
            if drawn is None:
                continue
            steps, mean, low, high = drawn
            style = tp.series_style(index)
            if low is not None:
                ax.fill_between(steps, low, high, color=style["color"], alpha=0.2, linewidth=0)
                values.extend([*low, *high])
            handles[name], = ax.plot(steps, mean, color=style["color"],
                                     linestyle=style["linestyle"], linewidth=1.6)
            values.extend(mean)
        x_labels = {curve.x_label() for group in groups.values() for curve in group.curves}
        label_panel(ax, panel, values,
                    x_labels.pop() if len(x_labels) == 1 else "step (transitions or decisions)")
    tp.legend_for(fig, handles, list(groups))
    fig.suptitle(f"training curves over seeds: {label} (line: mean over the seeds of each "
                 "run's moving average, band: min–max over the seeds)", fontsize=9)
    return fig


def plot_runs(args, parser):
    """--runs [--scratch]: one figure, or the single run's figure of today."""
    if args.curve:
        parser.error("give curve.csv files or --runs, not both")
    if args.label and len(args.label) != 1:
        parser.error(f"{len(args.label)} --label for one --runs folder")
    label = args.label[0] if args.label else run_labels([os.path.join(args.runs, "curve.csv")])[0]
    name = f"{args.name}_{slug(label)}" if args.out else args.name
    cloned = Runs(args.runs, label)
    if args.scratch is None and len(cloned.curves) == 1:
        curve = cloned.curves[0]
        tp.save(draw_run(curve), tp.output_dir(args, curve.path), name)
        if args.diagnostics:
            save_diagnostics(curve, tp.output_dir(args, curve.path), name)
        return
    method = os.path.basename(os.path.normpath(args.runs))
    groups = {runs_name(cloned, method, ", cloned" if args.scratch else ""): cloned}
    if args.scratch is not None:
        scratch = Runs(args.scratch, label)
        groups[runs_name(scratch, method, ", from scratch")] = scratch
    tp.save(draw_seeds(groups, label), args.out or args.runs, name)


def slug(text):
    return "".join(char if char.isalnum() or char in "-_" else "_" for char in text)


def main():
    parser = tp.parser(__doc__)
    parser.add_argument("curve", nargs="*", help="curve.csv of train-low or train-high")
    parser.add_argument("--runs", metavar="DIR", help="instead of curve files: a method's "
                        "training folder, DIR/curve.csv or DIR/seed-<s>/curve.csv")
    parser.add_argument("--scratch", metavar="DIR", help="with --runs: the same method trained "
                        "from scratch (runs/scratch/<method>, laid out likewise)")
    parser.add_argument("--label", action="append", help="a name per run, in order (default: "
                        "the differing part of the folder paths); with --runs one name")
    parser.add_argument("--name", default="training_curve", help="file name stem; with --out "
                        "the run's label is appended, the overlay gets _overlay")
    parser.add_argument("--diagnostics", action="store_true", help="also each run's PPO "
                        "diagnostics, as <name>_diagnostics")
    args = parser.parse_args()
    if args.runs is not None:
        plot_runs(args, parser)
        return
    if args.scratch is not None:
        parser.error("--scratch needs --runs")
    if not args.curve:
        parser.error("give curve.csv files or --runs DIR")
    if args.label and len(args.label) != len(args.curve):
        parser.error(f"{len(args.label)} --label for {len(args.curve)} curve files")
    labels = args.label or run_labels(args.curve)
    curves = [Curve(path, label) for path, label in zip(args.curve, labels)]
    for curve in curves:
        name = f"{args.name}_{slug(curve.label)}" if args.out else args.name
        tp.save(draw_run(curve), tp.output_dir(args, curve.path), name)
        if args.diagnostics:
            save_diagnostics(curve, tp.output_dir(args, curve.path), name)
    if len(curves) > 1:
        folder = args.out or os.path.commonpath(
            [os.path.dirname(os.path.abspath(path)) for path in args.curve])
        tp.save(draw_overlay(curves), folder, f"{args.name}_overlay")


if __name__ == "__main__":
    tp.run(main)

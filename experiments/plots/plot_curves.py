#!/usr/bin/python3
"""Training curves from the curve.csv of `tsrl train-low` (Stage I) or `tsrl train-high`
(Stage II): one figure per run with the panels its file has among episode return, profit,
entropy, explained variance and approximate KL, and with several runs also an overlay of all of
them. Thin lines are the rows, thick ones a moving average."""

import os

import numpy as np

import tsrlplots as tp


class Panel:
    def __init__(self, column, label, scale=1.0, log_if_wide=False):
        self.column, self.label, self.scale = column, label, scale
        self.log_if_wide = log_if_wide


PANELS = [
    Panel("episode_return", "episode return (raw reward, cents)"),
    Panel("profit", f"profit J per finished day ({tp.PROFIT_UNIT})", tp.PROFIT_SCALE),
    Panel("entropy", "policy entropy (nats)"),
    Panel("explained_var", "explained variance of the critic"),
    # runaway updates can sit orders of magnitude above the usual 1e-3..1e-2, and a zero
    # (an annealed-away learning rate) is no information on a log axis
    Panel("approx_kl", "approximate KL per update (nats)", log_if_wide=True),
]
# Stage II writes 0 in these when no day finished since the previous row: not a measurement.
ZERO_MEANS_NONE = {"episode_return", "profit"}


class Curve:
    """The panels one curve.csv has, as (steps, values) per column."""

    def __init__(self, path, label):
        table = tp.read_table(path, ["step"])
        self.path, self.label = path, label
        self.stage_two = "profit" in table.columns  # only train-high writes profit
        self.panels = [panel for panel in PANELS if panel.column in table.columns]
        if not self.panels:
            raise tp.InputError(f"{path}: missing column '{PANELS[0].column}' (it has none of "
                                f"{', '.join(panel.column for panel in PANELS)})")
        self.series = {panel.column: self.points(table.rows, panel) for panel in self.panels}

    def points(self, rows, panel):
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


def draw_run(curve):
    fig, axes = panel_axes(curve.panels)
    style = tp.series_style(0)
    for panel in curve.panels:
        ax, (steps, values) = axes[panel.column], curve.series[panel.column]
        ax.plot(steps, values, color=style["color"], linewidth=0.5, alpha=0.35)
        ax.plot(*moving_average(steps, values), color=style["color"], linewidth=1.6)
        label_panel(ax, panel, values, curve.x_label())
    fig.suptitle(f"training curve: {curve.label} (thin: per update, thick: moving average)",
                 fontsize=9)
    return fig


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


def slug(text):
    return "".join(char if char.isalnum() or char in "-_" else "_" for char in text)


def main():
    parser = tp.parser(__doc__)
    parser.add_argument("curve", nargs="+", help="curve.csv of train-low or train-high")
    parser.add_argument("--label", action="append", help="a name per run, in order (default: "
                        "the differing part of the folder paths)")
    parser.add_argument("--name", default="training_curve", help="file name stem; with --out "
                        "the run's label is appended, the overlay gets _overlay")
    args = parser.parse_args()
    if args.label and len(args.label) != len(args.curve):
        parser.error(f"{len(args.label)} --label for {len(args.curve)} curve files")
    labels = args.label or run_labels(args.curve)
    curves = [Curve(path, label) for path, label in zip(args.curve, labels)]
    for curve in curves:
        name = f"{args.name}_{slug(curve.label)}" if args.out else args.name
        tp.save(draw_run(curve), tp.output_dir(args, curve.path), name)
    if len(curves) > 1:
        folder = args.out or os.path.commonpath(
            [os.path.dirname(os.path.abspath(path)) for path in args.curve])
        tp.save(draw_overlay(curves), folder, f"{args.name}_overlay")


if __name__ == "__main__":
    tp.run(main)

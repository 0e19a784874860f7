#!/usr/bin/python3
"""Case study: one UAV's day under several methods on one map, from a trace folder written by
`tsrl eval --trace DIR` (DIR/<method>_u<uavs>/steps.csv and events.csv). One panel per method:
the UAV's flight path, its delivery stops, the depot, and every sensing task of the episode,
marked done by this UAV, assigned to it but missed, done by another UAV, or missed. Without
--uav/--date/--seed the UAV and episode whose sensing count differs most between the methods are
shown (the title says so)."""

import math
import os
import re

from matplotlib.ticker import MaxNLocator

import tsrlplots as tp

EVENT_COLUMNS = ["date", "seed", "t_min", "uav", "event", "task_id", "lng", "lat"]
STEP_COLUMNS = ["date", "seed", "t_min", "uav", "x_m", "y_m", "lng", "lat"]
# Events whose lng/lat is where the UAV itself is (task-assignment and expiry events carry the
# task's position instead, wherever the UAV is).
UAV_POSITION_EVENTS = {"order_assigned", "order_delivered", "sensing_done", "forced_return",
                       "charge_start", "charge_end"}
FOLDER_NAME = re.compile(r"^(?P<method>.+)_u(?P<uavs>\d+)$")

TASK_MARKS = {  # category -> how it is drawn and named in the legend
    "done_here": dict(marker="o", s=40, facecolor="#0072B2", edgecolor="black",
                      label="task done by this UAV"),
    "missed_here": dict(marker="X", s=60, facecolor="#D55E00", edgecolor="black",
                        label="task assigned to this UAV, missed"),
    "done_other": dict(marker="o", s=22, facecolor="none", edgecolor="grey",
                       label="task done by another UAV"),
    "missed": dict(marker="x", s=22, color="grey", label="task missed (not done by any UAV)"),
}


class Episode:
    """What one method's events say about one (date, seed) episode."""

    def __init__(self):
        self.task_positions = {}  # task id -> (lng, lat)
        self.done_by = {}  # task id -> UAV
        self.assigned_to = {}  # task id -> set of UAVs it was ever given to
        self.uav_positions = {}  # UAV -> [(t_min, lng, lat)] from its own events
        self.deliveries = {}  # UAV -> [(lng, lat)]

    def add(self, row):
        uav, event = row.count("uav"), row["event"]
        where = (row.num("lng"), row.num("lat"))
        if row["task_id"].strip():
            task = row.count("task_id")
            self.task_positions.setdefault(task, where)
            if event == "sensing_done":
                self.done_by[task] = uav
            elif event == "sensing_assigned":
                self.assigned_to.setdefault(task, set()).add(uav)
        if event in UAV_POSITION_EVENTS and uav >= 0:
            self.uav_positions.setdefault(uav, []).append((row.num("t_min"), *where))
        if event == "order_delivered":
            self.deliveries.setdefault(uav, []).append(where)

    def sensed(self, uav):
        return sum(1 for done in self.done_by.values() if done == uav)

    def task_category(self, task, uav):
        if task in self.done_by:
            return "done_here" if self.done_by[task] == uav else "done_other"
        return "missed_here" if uav in self.assigned_to.get(task, ()) else "missed"


class MethodTrace:
    def __init__(self, folder, method, uavs):
        self.folder, self.method, self.uavs = folder, method, uavs
        self.steps_path = os.path.join(folder, "steps.csv")
        self.events_path = os.path.join(folder, "events.csv")
        self.episodes = {}  # (date, seed) -> Episode

    def read_events(self):
        for row in tp.open_rows(self.events_path, EVENT_COLUMNS)[1]:
            key = (row["date"], row.count("seed"))
            self.episodes.setdefault(key, Episode()).add(row)

    def read_path(self, date, seed, uav):
        """(path, depot): the UAV's step-end positions merged with its own events by time, so
        the path passes through its stops and tasks; and the depot's (lng, lat)."""
        path, depot = [], None
        for row in tp.open_rows(self.steps_path, STEP_COLUMNS)[1]:
            if depot is None and row.num("x_m") == 0 and row.num("y_m") == 0:
                depot = (row.num("lng"), row.num("lat"))  # x, y are metres from the depot
            if (row["date"], row.count("seed"), row.count("uav")) == (date, seed, uav):
                path.append((row.num("t_min"), row.num("lng"), row.num("lat")))
        if depot is None:
            raise tp.InputError(f"{self.steps_path}: no row at the depot (x_m = y_m = 0)")
        path += self.episodes[(date, seed)].uav_positions.get(uav, [])
        return [(lng, lat) for _, lng, lat in sorted(path)], depot


def discover(trace_dir):
    """Every <method>_u<uavs> subfolder holding steps.csv and events.csv."""
    if not os.path.isdir(trace_dir):
        raise tp.InputError(f"{trace_dir}: no such folder")
    traces = []
    for name in sorted(os.listdir(trace_dir)):
        match = FOLDER_NAME.match(name)
        folder = os.path.join(trace_dir, name)
        if match and all(os.path.isfile(os.path.join(folder, file))
                         for file in ("steps.csv", "events.csv")):
            traces.append(MethodTrace(folder, match["method"], int(match["uavs"])))
    if not traces:
        raise tp.InputError(f"{trace_dir}: no <method>_u<uavs> folder with steps.csv and "
                            "events.csv")
    return traces


def select_traces(traces, uavs, methods, trace_dir):
    """The traces of one fleet size (given, or the one most methods were traced at)."""
    if uavs is None:
        sizes = sorted({trace.uavs for trace in traces})
        uavs = max(sizes, key=lambda size: sum(trace.uavs == size for trace in traces))
    chosen = [trace for trace in traces if trace.uavs == uavs
              and (not methods or trace.method in methods)]
    if not chosen:
        wanted = f"methods {', '.join(methods)} at " if methods else ""
        raise tp.InputError(f"{trace_dir}: no trace of {wanted}{uavs} UAVs (folders: "
                            f"{', '.join(os.path.basename(trace.folder) for trace in traces)})")
    return chosen


def choose_case(traces, uav, date, seed):
    """(date, seed, uav) among the given restrictions whose sensing count differs most
    between the methods (ties: more tasks sensed in all, then the earliest)."""
    episodes = sorted(set.intersection(*(set(trace.episodes) for trace in traces)))
    candidates = [(day, episode_seed, candidate)
                  for day, episode_seed in episodes
                  if date in (None, day) and seed in (None, episode_seed)
                  for candidate in range(traces[0].uavs) if uav in (None, candidate)]
    if not candidates:
        raise tp.InputError(f"{os.path.dirname(traces[0].folder)}: no episode of every method "
                            f"matches --date {date} --seed {seed} --uav {uav}")

    def score(case):
        counts = [trace.episodes[case[:2]].sensed(case[2]) for trace in traces]
        return max(counts) - min(counts), sum(counts)

    return max(candidates, key=score)  # max keeps the first of equal scores


def map_limits(panels):
    """One window for every panel (lng range, lat range) holding all that is drawn, padded."""
    points = [point for _, path, depot, episode in panels
              for point in path + [depot] + list(episode.task_positions.values())]
    lngs, lats = zip(*points)
    pad = 0.05 * max(max(lngs) - min(lngs), max(lats) - min(lats), 1e-3)
    return (min(lngs) - pad, max(lngs) + pad), (min(lats) - pad, max(lats) + pad)


def draw_panel(ax, trace, path, depot, episode, uav):
    lngs, lats = zip(*path) if path else ((), ())
    ax.plot(lngs, lats, color="#444444", linewidth=0.9, label="flight path of this UAV")
    for category, mark in TASK_MARKS.items():
        tasks = [position for task, position in sorted(episode.task_positions.items())
                 if episode.task_category(task, uav) == category]
        if tasks:
            ax.scatter(*zip(*tasks), zorder=3, linewidths=1.0, **mark)
    stops = episode.deliveries.get(uav, [])
    if stops:
        ax.scatter(*zip(*stops), marker="^", s=14, color="black", zorder=3,
                   label="delivery stop of this UAV")
    ax.scatter(*depot, marker="*", s=160, color="gold", edgecolor="black", zorder=4,
               label="depot")
    ax.set_title(f"{trace.method}: UAV {uav} sensed {episode.sensed(uav)}, "
                 f"delivered {len(stops)}")


def legend_of_all_panels(fig, axes):
    """One legend entry per kind of mark drawn in any panel (a panel may lack some)."""
    entries = {}
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels()):
            entries.setdefault(label, handle)
    tp.legend_below(fig, list(entries.values()), list(entries.keys()))


def chosen_parts(args):
    """What the script chose rather than was told: 'UAV and day', 'UAV', 'day' or None."""
    parts = [name for name, free in (("UAV", args.uav is None),
                                     ("day", args.date is None or args.seed is None)) if free]
    return " and ".join(parts) or None


def title(case, counts, chosen):
    date, seed, uav = case
    text = f"UAV {uav} on {date} (episode seed {seed})"
    if chosen:
        text += (f": chosen as the {chosen} whose sensing count differs most between the "
                 f"methods ({min(counts)} to {max(counts)} tasks)")
    return text


def draw_maps(panels, uav):
    """One map per method, all on the same window, with one legend for all."""
    lng_range, lat_range = map_limits(panels)
    fig, axes = tp.panel_grid(len(panels), width=4.2, height=4.2,
                              rows=math.ceil(len(panels) / 4))
    for ax in list(axes.flat)[len(panels):]:
        ax.set_visible(False)
    for ax, (trace, path, depot, episode) in zip(axes.flat, panels):
        draw_panel(ax, trace, path, depot, episode, uav)
        ax.xaxis.set_major_locator(MaxNLocator(4))
        ax.set_xlim(lng_range)
        ax.set_ylim(lat_range)
        # a degree of longitude is cos(latitude) as long as one of latitude: this aspect keeps
        # distances equal in both directions
        ax.set_aspect(1 / math.cos(math.radians(sum(lat_range) / 2)))
        ax.set_xlabel("longitude (°E)")
        ax.set_ylabel("latitude (°N)")
    legend_of_all_panels(fig, axes.flat[:len(panels)])
    return fig


def main():
    parser = tp.parser(__doc__)
    parser.add_argument("trace", help="folder given to `tsrl eval --trace`")
    parser.add_argument("--uavs", type=int, help="fleet size (default: the one with the most "
                        "traced methods)")
    parser.add_argument("--methods", help="comma-separated method folder labels, e.g. "
                        "SFG,TSRL,SFG-learned (default: all at that fleet size)")
    parser.add_argument("--uav", type=int, help="UAV index")
    parser.add_argument("--date", help="day, YYYY-MM-DD")
    parser.add_argument("--seed", type=int, help="episode seed")
    parser.add_argument("--name", default="case_study", help="file name stem of the figure")
    args = parser.parse_args()
    methods = args.methods.split(",") if args.methods else None
    traces = select_traces(discover(args.trace), args.uavs, methods, args.trace)
    for trace in traces:
        trace.read_events()
    case = choose_case(traces, args.uav, args.date, args.seed)
    date, seed, uav = case
    panels = [(trace, *trace.read_path(date, seed, uav), trace.episodes[(date, seed)])
              for trace in traces]
    fig = draw_maps(panels, uav)
    counts = [episode.sensed(uav) for _, _, _, episode in panels]
    text = title(case, counts, chosen_parts(args))
    fig.suptitle(text, fontsize=9)
    print(f"case: {text}, {traces[0].uavs} UAVs")
    tp.save(fig, args.out or args.trace, args.name)


if __name__ == "__main__":
    tp.run(main)

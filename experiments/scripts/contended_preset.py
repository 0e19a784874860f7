#!/usr/bin/python3
"""Writes a contended-world preset from a headroom map (docs/methods.md §17):

    experiments/scripts/contended_preset.py SWEEP_CSV --base hangzhou --out FILE

The world is the map's cell where the fair planner gains most over SFG by a rule that looks at
no learned method: the highest lower end of Rollout's 95 % interval against SFG (under the
cell's learned controller), ties to the higher Δ, then the earlier cell. The preset is the base
preset's file with the cell's grid values put in, and a header that says where they came from:
the rule, the sweep, and every candidate's numbers.
"""

import argparse
import csv
import os
import re
import sys

GRID = ("uav.count", "sensing.count", "weather.synthetic.mean_speed_ms")
CONFIGS = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "configs")


class PresetError(Exception):
    pass


def number(row, key, path):
    text = row.get(key, "")
    try:
        value = float(text)
    except ValueError:
        raise PresetError(f"{path}: {row.get('cell', '?')}: column '{key}' is '{text}', not a "
                          "number") from None
    if value != value or value in (float("inf"), float("-inf")):
        raise PresetError(f"{path}: {row.get('cell', '?')}: column '{key}' is not finite")
    return value


def candidates(path):
    """(cell, grid values, Δ, low, high) of every cell's Rollout row against SFG."""
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
    except (OSError, UnicodeDecodeError, csv.Error) as e:
        raise PresetError(f"{path}: {e}") from None
    found = []
    for row in rows:
        if row.get("method", "").partition("+")[0] != "Rollout":
            continue
        missing = [k for k in GRID + ("delta_vs_reference", "reference_ci_low",
                                      "reference_ci_high") if k not in row]
        if missing:
            raise PresetError(f"{path}: no column {missing[0]} (a headroom map's sweep.csv has it)")
        if row.get("reference") != "SFG":
            raise PresetError(f"{path}: {row['cell']}: Rollout's reference is "
                              f"'{row.get('reference')}', not SFG")
        values = {k: row[k] for k in GRID}
        for k, v in values.items():
            if not re.fullmatch(r"[0-9]+(\.[0-9]+)?", v):
                raise PresetError(f"{path}: {row['cell']}: {k} = '{v}' is not a plain number")
        found.append((row["cell"], values, number(row, "delta_vs_reference", path),
                      number(row, "reference_ci_low", path), number(row, "reference_ci_high", path)))
    if not found:
        raise PresetError(f"{path}: no Rollout row: not a headroom map")
    return found


def chosen(found):
    return max(found, key=lambda c: (c[3], c[2], -found.index(c)))


def with_value(text, key, value, base):
    """The preset's text with `key`'s one line (found under its sections, two spaces a level,
    as the presets are written) set to `value`, its comment kept."""
    path, out, done = key.split("."), [], False
    sections = []
    for line in text.splitlines(keepends=True):
        m = re.match(r"( *)([A-Za-z_]+):(\s*)([^#\n]*?)(\s*(#.*)?)$", line.rstrip("\n"))
        if m and not line.lstrip().startswith("#"):
            depth = len(m.group(1)) // 2
            sections = sections[:depth] + [m.group(2)]
            if sections == path:
                if done:
                    raise PresetError(f"{base}.yaml: {key} is written twice")
                line = f"{m.group(1)}{m.group(2)}:{m.group(3) or ' '}{value}{m.group(5)}\n"
                done = True
        out.append(line)
    if not done:
        raise PresetError(f"{base}.yaml: no line for {key}")
    return "".join(out)


def preset_text(base, path, found, winner):
    with open(os.path.join(CONFIGS, f"{base}.yaml"), encoding="utf-8") as f:
        text = f.read()
    cell, values, delta, low, high = winner
    for key, value in values.items():
        text = with_value(text, key, value, base)
    lines = [f"# tsrl preset: {base} in its contended world (docs/methods.md §17), written by",
             "# experiments/scripts/contended_preset.py from the headroom map",
             f"#   {path}",
             "# The rule (it looks at no learned method): the cell whose Rollout (fair futures) has",
             "# the highest lower end of its 95 % interval against SFG, both under the cell's",
             "# learned controller. Every cell (Rollout's Δ vs SFG, its interval):"]
    for c, v, d, lo, hi in found:
        mark = "  <- chosen" if c == cell else ""
        lines.append(f"#   {c} " + ", ".join(f"{k} = {x}" for k, x in v.items()) +
                     f": {d * 100:+.2f} % [{lo * 100:+.2f}, {hi * 100:+.2f}]{mark}")
    lines.append(f"# Everything else is {base}.yaml's.")
    body = re.sub(r"\A(#[^\n]*\n)+", "", text)  # the base's own header goes
    return "\n".join(lines) + "\n" + body


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweep", help="a headroom map's sweep.csv")
    parser.add_argument("--base", required=True, help="the preset the map was made of")
    parser.add_argument("--out", required=True, help="the preset file to write")
    args = parser.parse_args()
    if not re.fullmatch(r"[a-z][a-z0-9_-]*", args.base) or not os.path.isfile(
            os.path.join(CONFIGS, f"{args.base}.yaml")):
        print(f"contended_preset.py: error: --base '{args.base}' is not a preset of "
              "experiments/configs", file=sys.stderr)
        return 2
    try:
        found = candidates(args.sweep)
        text = preset_text(args.base, args.sweep, found, chosen(found))
    except PresetError as e:
        print(f"contended_preset.py: error: {e}", file=sys.stderr)
        return 2
    with open(args.out + ".tmp", "w", encoding="utf-8") as f:
        f.write(text)
    os.replace(args.out + ".tmp", args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

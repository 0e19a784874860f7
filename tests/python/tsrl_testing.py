"""What the Python tests share: the built tsrl and a small synthetic city made by it (a session
fixture, in conftest.py). Imported by the test files; pytest puts this folder on sys.path."""

import csv
import datetime
import os
import subprocess

import pytest

import tsrl

BUILD = os.environ.get("TSRL_BUILD", os.path.join(os.path.dirname(__file__), "..", "..", "build"))
TSRL = os.path.join(BUILD, "tsrl")
UAVS = 6
TASKS = 30
SETS = ["uav.count=%d" % UAVS, "sensing.count=%d" % TASKS]


def run_tsrl(*args, check=True):
    proc = subprocess.run([TSRL, *args], capture_output=True, text=True,
                          env={**os.environ, "TSRL_QUIET": "1"})
    if check and proc.returncode != 0:
        raise AssertionError("tsrl %s failed (%d): %s" % (" ".join(args), proc.returncode,
                                                         proc.stderr))
    return proc


def make_city(path, extra_sets=()):
    """A synthetic Hangzhou of UAVS UAVs and TASKS tasks a day over 15 days, at `path`;
    `extra_sets` (key=value) make another one over the same days."""
    base = tsrl.config("hangzhou")
    start = base["city.start_date"].strip("'\"")
    year, month, day = (int(x) for x in start.split("-"))
    end = datetime.date(year, month, day) + datetime.timedelta(days=14)
    sets = SETS + ["city.end_date=%s" % end.isoformat()] + list(extra_sets)
    set_args = [a for s in sets for a in ("--set", s)]
    run_tsrl("preprocess", "--synthetic", "--config", "hangzhou", *set_args, "--out", path)
    run_tsrl("fetch-weather", "--synthetic", "--out", path)
    return path


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def untrained_deco(city_dir, folder):
    """An untrained velocity controller and DECO (`tsrl init-model`: random weights) under
    `folder`: (low, models), as `--low` and `--models` take them. Skips the test when this tsrl
    was built without libtorch."""
    low, models = os.path.join(folder, "low"), os.path.join(folder, "models")
    made = run_tsrl("init-model", "--method", "low", "--data", city_dir, "--out", low,
                    check=False)
    if made.returncode != 0 and "libtorch" in made.stderr + made.stdout:
        pytest.skip("this tsrl has no libtorch: no untrained models to fly")
    assert made.returncode == 0, made.stderr
    run_tsrl("init-model", "--method", "deco", "--data", city_dir, "--low", low, "--out",
             os.path.join(models, "deco"))
    return low, models

"""experiments/python/ppo_dispatch.py, the worked example of docs/python.md, runs end to end: a
couple of PPO updates against tsrl.DispatchEnv and the comparison by tsrl.evaluate."""

import os
import subprocess
import sys

import pytest

import tsrl

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE = os.environ.get("TSRL_SOURCE", os.path.join(HERE, "..", ".."))
BUILD = os.environ.get("TSRL_BUILD", os.path.join(SOURCE, "build"))


def test_ppo_example_trains_and_is_compared_with_the_heuristics(tmp_path):
    pytest.importorskip("torch")
    city = str(tmp_path / "city")
    quiet = {**os.environ, "TSRL_QUIET": "1"}
    tsrl_bin = os.path.join(BUILD, "tsrl")
    sets = ["--set", "uav.count=5", "--set", "sensing.count=20"]
    base = tsrl.config("hangzhou")
    start = base["city.start_date"].strip("'\"")
    end = str(__import__("datetime").date.fromisoformat(start) +
              __import__("datetime").timedelta(days=14))
    subprocess.run([tsrl_bin, "preprocess", "--synthetic", "--config", "hangzhou", *sets,
                    "--set", "city.end_date=" + end, "--out", city], check=True, env=quiet,
                   capture_output=True)
    subprocess.run([tsrl_bin, "fetch-weather", "--synthetic", "--out", city], check=True,
                   env=quiet, capture_output=True)
    out = str(tmp_path / "eval")
    proc = subprocess.run([sys.executable, os.path.join(SOURCE, "experiments", "python",
                                                        "ppo_dispatch.py"),
                           "--city", city, "--updates", "2", "--steps", "8", "--num-envs", "2",
                           "--eval-days", "1", "--eval-seeds", "1", "--out", out],
                          capture_output=True, text=True, env=quiet, timeout=500)
    assert proc.returncode == 0, proc.stderr
    assert "update 2:" in proc.stdout
    lines = [l for l in proc.stdout.splitlines() if l.startswith("PPO (Python)")]
    assert len(lines) == 1, proc.stdout
    assert os.path.exists(os.path.join(out, "summary.csv"))

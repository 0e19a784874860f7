#!/usr/bin/env python3
"""Macro steps per second of tsrl.DispatchEnv from Python with random valid actions, at
num_envs = 1, 16 and 64, next to the same environments stepped from C++ (step_randomly: the
same decisions' distribution, no Python) in the same run; the overhead of one step() call
beyond the C++ step it makes, at each num_envs; and 64 environments on two threads. Records its
figures in $TSRL_BENCH_RESULTS (name,value,unit).

    python3 bench/python_env_bench.py BUILD_DIR
"""

import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np


def make_city(tsrl_binary, folder):
    run = lambda *a: subprocess.run([tsrl_binary, *a], check=True, capture_output=True,
                                    env={**os.environ, "TSRL_QUIET": "1"})
    run("preprocess", "--synthetic", "--config", "hangzhou", "--out", folder)
    run("fetch-weather", "--synthetic", "--out", folder)


def python_rate(tsrl, city, num_envs, steps, threads=1):
    """Macro steps per second from Python, the numpy draw of the actions (the "policy")
    included, and the median overhead of one step() call: its wall time beyond the C++ step
    inside it (the module times that part, env._env.step_seconds). The median, since a call
    the VM preempts in its Python part would weigh on a mean."""
    env = tsrl.DispatchEnv(city, num_envs=num_envs, seed=1, threads=threads)
    rng = np.random.default_rng(0)
    obs, _ = env.reset()
    for _ in range(20):  # warm-up
        obs, *_ = env.step(tsrl.random_valid_actions(obs, rng))
    overheads = []
    t0 = time.perf_counter()
    for _ in range(steps):
        actions = tsrl.random_valid_actions(obs, rng)
        t1 = time.perf_counter()
        in_cpp = env._env.step_seconds
        obs, *_ = env.step(actions)
        overheads.append(time.perf_counter() - t1 - (env._env.step_seconds - in_cpp))
    total = time.perf_counter() - t0
    return steps * num_envs / total, statistics.median(overheads) * 1e6


def cpp_rate(tsrl, city, num_envs, steps):
    env = tsrl.DispatchEnv(city, num_envs=num_envs, seed=1)
    env.reset()
    env._env.step_randomly(20, 7)
    return steps * num_envs / env._env.step_randomly(steps, 7)


def record(name, value, unit):
    path = os.environ.get("TSRL_BENCH_RESULTS")
    print("%-40s %12.2f %s" % (name, value, unit))
    if path:
        with open(path, "a") as f:
            f.write("%s,%.4f,%s\n" % (name, value, unit))


def main():
    build = sys.argv[1] if len(sys.argv) > 1 else "build"
    sys.path.insert(0, os.path.join(build, "python"))
    import tsrl
    with tempfile.TemporaryDirectory() as scratch:
        folder = os.path.join(scratch, "hangzhou")
        make_city(os.path.join(build, "tsrl"), folder)
        city = tsrl.load_city(folder)
        print("synthetic Hangzhou, %s UAVs, %s sensing tasks, random valid actions"
              % (city.config["uav.count"], city.config["sensing.count"]))
        # Best of three, Python and C++ interleaved: the fastest of each is the least disturbed
        # by whatever else the machine runs.
        for n, steps in ((1, 6000), (16, 600), (64, 200)):
            runs = [(python_rate(tsrl, city, n, steps), cpp_rate(tsrl, city, n, steps))
                    for _ in range(3)]
            py = max(r[0][0] for r in runs)
            cpp = max(r[1] for r in runs)
            record("python_env_steps_per_s_n%d" % n, py, "macro steps/s")
            record("cpp_env_steps_per_s_n%d" % n, cpp, "macro steps/s")
            record("python_over_cpp_n%d" % n, 100 * py / cpp, "%")
            # One step() call beyond the C++ step: the actions' conversion and check, the
            # returned arrays and dicts (the numpy draw of the actions is not in it). Least
            # disturbed of the three.
            record("python_overhead_per_call_n%d" % n, min(r[0][1] for r in runs), "us")
        # The same 64 environments stepped on two threads (identical results, tested).
        py2 = max(python_rate(tsrl, city, 64, 200, threads=2)[0] for _ in range(3))
        record("python_env_steps_per_s_n64_threads2", py2, "macro steps/s")


if __name__ == "__main__":
    main()

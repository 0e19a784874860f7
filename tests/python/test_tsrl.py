"""The Python module `tsrl` (docs/python.md) against the CLI it mirrors, on a small synthetic
city made by the built `tsrl`. Run by ctest (python.*) with PYTHONPATH=build/python and
TSRL_BUILD=build; by hand: PYTHONPATH=build/python TSRL_BUILD=build python3 -m pytest tests/python
"""

import csv
import datetime
import os
import subprocess
import sys

import numpy as np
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


@pytest.fixture(scope="session")
def city_dir(tmp_path_factory):
    path = str(tmp_path_factory.mktemp("city") / "hangzhou")
    base = tsrl.config("hangzhou")
    start = base["city.start_date"].strip("'\"")
    year, month, day = (int(x) for x in start.split("-"))
    end = datetime.date(year, month, day) + datetime.timedelta(days=14)
    sets = SETS + ["city.end_date=%s" % end.isoformat()]
    set_args = [a for s in sets for a in ("--set", s)]
    run_tsrl("preprocess", "--synthetic", "--config", "hangzhou", *set_args, "--out", path)
    run_tsrl("fetch-weather", "--synthetic", "--out", path)
    return path


@pytest.fixture(scope="session")
def city(city_dir):
    return tsrl.load_city(city_dir)


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def play_day(env, policy):
    """Plays environment 0's day to its end; returns its final metrics and the rewards."""
    obs, info = env.reset()
    start = float(info["profit"][0])
    rewards = []
    for _ in range(100000):
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        rewards.append(float(reward[0]))
        if terminated[0]:
            return info["final"][0], start, rewards
    raise AssertionError("the day did not end")


# --- parity with the CLI -------------------------------------------------------------------


def test_a_day_played_with_sfg_has_the_profit_of_tsrl_eval(city, city_dir, tmp_path):
    date = city.days("test")[0]
    env = tsrl.DispatchEnv(city, episodes=[(date, 2)])
    final, start, rewards = play_day(env, tsrl.heuristic("SFG"))
    assert final["date"] == date and final["seed"] == 2
    out = str(tmp_path / "eval")
    run_tsrl("eval", "--data", city_dir, "--baseline", "SFG", "--days", "1", "--seeds", "2",
             "--split", "test", "--out", out)
    (row,) = read_csv(os.path.join(out, "results.csv"))
    assert row["date"] == date and row["seed"] == "2"
    assert "%.4f" % final["profit"] == row["profit"]
    assert final["orders_done"] == int(row["orders_done"])
    assert final["sensing_done"] == int(row["sensing_done"])
    # The rewards are the day's J, step by step.
    assert start + sum(rewards) == pytest.approx(final["profit"], rel=1e-9)


def test_evaluate_matches_tsrl_eval_and_sfg_from_python_ties_sfg_exactly(city, city_dir,
                                                                         tmp_path):
    out = str(tmp_path / "py")
    rows = tsrl.evaluate(tsrl.heuristic("SFG"), city, baselines=["SFG", "DFG"], uavs=[UAVS],
                         seeds=[0, 1], days=2, name="SFG from Python", out=out)
    by_name = {r["method"]: r for r in rows}
    assert set(by_name) == {"SFG", "DFG", "SFG from Python"}
    mine = by_name["SFG from Python"]
    assert mine["profit_mean"] == by_name["SFG"]["profit_mean"]
    best = max(("SFG", "DFG"), key=lambda m: by_name[m]["profit_mean"])
    if best == "SFG":
        assert mine["delta_vs_best_baseline"] == 0
    cli = str(tmp_path / "cli")
    run_tsrl("eval", "--data", city_dir, "--baseline", "SFG,DFG", "--days", "2", "--seeds",
             "0,1", "--uavs", str(UAVS), "--out", cli)
    cli_rows = {r["method"]: r for r in read_csv(os.path.join(cli, "summary.csv"))}
    py_rows = {r["method"]: r for r in read_csv(os.path.join(out, "summary.csv"))}
    for method in ("SFG", "DFG"):
        for column in ("profit_mean", "profit_std", "delta_vs_best_baseline", "delta_ci_low",
                       "delta_ci_high", "p_improve"):
            assert py_rows[method][column] == cli_rows[method][column], (method, column)
    assert len(read_csv(os.path.join(out, "results.csv"))) == 3 * 2 * 2


def test_the_learned_velocity_controller_and_learned_baselines_fly_as_in_tsrl_eval(
        city, city_dir, tmp_path):
    low, models = str(tmp_path / "low"), str(tmp_path / "models")
    made = run_tsrl("init-model", "--method", "low", "--data", city_dir, "--out", low,
                    check=False)
    if made.returncode != 0 and "libtorch" in made.stderr + made.stdout:
        pytest.skip("this tsrl has no libtorch: no untrained models to fly")
    assert made.returncode == 0, made.stderr
    run_tsrl("init-model", "--method", "deco", "--data", city_dir, "--low", low, "--out",
             os.path.join(models, "deco"))
    out, cli = str(tmp_path / "py"), str(tmp_path / "cli")
    rows = tsrl.evaluate(tsrl.heuristic("SFG"), city, baselines=["SFG", "DECO"], models=models,
                         low=low, speed="learned", uavs=[UAVS], seeds=[0, 1], days=1, out=out)
    assert {r["method"] for r in rows} == {"SFG", "DECO", "policy"}
    run_tsrl("eval", "--data", city_dir, "--baseline", "SFG", "--speed", "learned", "--low", low,
             "--days", "1", "--seeds", "0,1", "--uavs", str(UAVS), "--out", cli)
    mine = [r for r in read_csv(os.path.join(out, "results.csv")) if r["method"] == "policy"]
    theirs = read_csv(os.path.join(cli, "results.csv"))
    assert [r["method"] for r in theirs] == ["SFG+learned"] * 2
    assert [(r["date"], r["seed"], r["profit"]) for r in mine] == \
        [(r["date"], r["seed"], r["profit"]) for r in theirs]
    with pytest.raises(ValueError, match="low"):
        tsrl.DispatchEnv(city, speed="learned", low=str(tmp_path / "nowhere"))


def test_the_tuned_constant_speed_flies_as_in_tsrl_eval(city, city_dir, tmp_path):
    tuned, cli, out = str(tmp_path / "tuned"), str(tmp_path / "cli"), str(tmp_path / "py")
    run_tsrl("tune-speed", "--data", city_dir, "--uavs", str(UAVS), "--fractions", "0.6,0.9",
             "--days", "1", "--seeds", "1", "--out", tuned)
    tsrl.evaluate(tsrl.heuristic("DFG"), city, baselines=["SFG"], speed="tuned", tuned=tuned,
                  uavs=[UAVS], seeds=[0], days=1, out=out)
    run_tsrl("eval", "--data", city_dir, "--baseline", "DFG", "--speed", "tuned", "--tuned",
             tuned, "--days", "1", "--seeds", "0", "--uavs", str(UAVS), "--out", cli)
    (mine,) = [r for r in read_csv(os.path.join(out, "results.csv")) if r["method"] == "policy"]
    (theirs,) = read_csv(os.path.join(cli, "results.csv"))
    assert theirs["method"] == "DFG+tuned"
    assert mine["profit"] == theirs["profit"]
    with pytest.raises(ValueError, match="tuned"):
        tsrl.DispatchEnv(city, speed="tuned")


# --- shapes, resets, seeds, threads --------------------------------------------------------


def test_observations_have_the_documented_shapes_and_dtypes(city):
    env = tsrl.DispatchEnv(city, num_envs=3, seed=1)
    obs, info = env.reset()
    assert set(obs) == set(tsrl.OBSERVATION_KEYS)
    n, u, t = 3, UAVS, TASKS
    expected = {"uav": ((n, u, len(tsrl.UAV_COLUMNS)), np.float32),
                "task": ((n, t, len(tsrl.TASK_COLUMNS)), np.float32),
                "global": ((n, len(tsrl.GLOBAL_COLUMNS)), np.float32),
                "uav_mask": ((n, u), np.bool_), "task_mask": ((n, t), np.bool_),
                "pair_mask": ((n, u, t + 1), np.bool_), "carrying": ((n, u), np.bool_),
                "added_distance_m": ((n, u, t), np.float32),
                "distance_m": ((n, u, t), np.float32)}
    for key, (shape, dtype) in expected.items():
        assert obs[key].shape == shape, key
        assert obs[key].dtype == dtype, key
    # Every environment is at a decision: some UAV has a valid task, and the null action of a
    # valid UAV is valid.
    assert obs["uav_mask"].any(axis=1).all()
    assert (obs["pair_mask"][:, :, 0] == obs["uav_mask"]).all()
    assert (obs["pair_mask"][:, :, 1:].any(axis=2) == obs["uav_mask"]).all()
    assert info["final"] == []
    assert "battery" in tsrl.UAV_COLUMNS


def test_a_finished_day_resets_its_environment(city):
    env = tsrl.DispatchEnv(city, num_envs=2, seed=3)
    obs, info = env.reset()
    rng = np.random.default_rng(0)
    for _ in range(100000):
        obs, reward, terminated, truncated, info = env.step(tsrl.random_valid_actions(obs, rng))
        assert not truncated.any()
        if terminated.any():
            break
    e = int(np.flatnonzero(terminated)[0])
    final = [f for f in info["final"] if f["env"] == e]
    assert len(final) == 1
    assert final[0]["orders_total"] > 0
    # The environment is at the first decision of its next day: what a new environment on
    # that (day, seed) shows after reset.
    date = str(np.datetime64(int(info["day"][e]), "D"))
    seed = int(info["episode_seed"][e])
    fresh_obs, fresh_info = tsrl.DispatchEnv(city, episodes=[(date, seed)]).reset()
    assert info["micro_step"][e] == fresh_info["micro_step"][0]
    assert info["profit"][e] == fresh_info["profit"][0]
    for key in tsrl.OBSERVATION_KEYS:
        assert np.array_equal(obs[key][e], fresh_obs[key][0]), key


def play_random(env, steps, seed=0):
    rng = np.random.default_rng(seed)
    obs, _ = env.reset()
    trace = []
    for _ in range(steps):
        obs, reward, terminated, _, info = env.step(tsrl.random_valid_actions(obs, rng))
        trace.append((reward.copy(), terminated.copy(), obs["uav"].copy(), info["day"].copy()))
    return trace


def same(a, b):
    return all(all(np.array_equal(x, y) for x, y in zip(p, q)) for p, q in zip(a, b))


def test_seeds_reproduce_and_thread_counts_give_identical_results(city):
    one = play_random(tsrl.DispatchEnv(city, num_envs=4, seed=5), 150)
    again = play_random(tsrl.DispatchEnv(city, num_envs=4, seed=5), 150)
    threads = play_random(tsrl.DispatchEnv(city, num_envs=4, seed=5, threads=2), 150)
    other = play_random(tsrl.DispatchEnv(city, num_envs=4, seed=6), 150)
    assert same(one, again)
    assert same(one, threads)
    assert not same(one, other)
    # reset(seed=...) restarts the draw as if the environment were new with that seed.
    env = tsrl.DispatchEnv(city, num_envs=4, seed=9)
    _, info9 = env.reset(seed=5)
    _, info5 = tsrl.DispatchEnv(city, num_envs=4, seed=5).reset()
    assert np.array_equal(info9["day"], info5["day"])
    assert np.array_equal(info9["episode_seed"], info5["episode_seed"])


def test_several_decisions_per_step_and_the_array_form(city):
    env = tsrl.DispatchEnv(city, num_envs=2, seed=2)
    obs, _ = env.reset()
    sfg = tsrl.heuristic("SFG")
    actions = sfg(obs)
    assert actions.shape == (2, 2) and actions.dtype == np.int64
    u, t = (int(x) for x in actions[0])
    # The same task twice in one list: the second is checked against the state the first left.
    with pytest.raises(ValueError, match="decision 1"):
        env.step([[(u, t), (u, t)], []])
    # A decision, then a null one, is the decision alone; an empty list is no decision.
    twin = tsrl.DispatchEnv(city, num_envs=2, seed=2)
    twin.reset()
    valid = int(np.flatnonzero(obs["uav_mask"][1])[0])
    _, r_list, _, _, _ = env.step([[(u, t), (u, -1)], []])
    _, r_pair, _, _, _ = twin.step([(u, t), (valid, -1)])
    assert np.array_equal(r_list, r_pair)


# --- bad input ---------------------------------------------------------------------------


def snapshot(obs):
    return {k: v.copy() for k, v in obs.items()}


def test_wrong_actions_raise_value_error_and_change_nothing(city):
    env = tsrl.DispatchEnv(city, num_envs=2, seed=4)
    obs, _ = env.reset()
    before = snapshot(obs)
    good = tsrl.heuristic("SFG")(obs)
    u, t = int(good[0][0]), int(good[0][1])
    invalid_uav, invalid_task = np.argwhere(~obs["pair_mask"][1][:, 1:])[0]
    cases = {
        "out of range": np.array([good[0], [0, 10000]]),
        "negative": np.array([good[0], [-7, 0]]),
        "not allowed": np.array([good[0], [invalid_uav, invalid_task]]),
        "wrong shape": np.array([good[0]]),
        "wrong width": np.zeros((2, 3), dtype=np.int64),
        "float dtype": good.astype(np.float64),
        "taken twice": [[(u, t), (u, t)], tuple(good[1])],
        "not a pair": [(1, 2, 3), tuple(good[1])],
        "a string": "SFG",
        "floats in a list": [(0.5, 1), tuple(good[1])],
        "too few": [tuple(good[0])],
    }
    for label, actions in cases.items():
        with pytest.raises(ValueError) as error:
            env.step(actions)
        message = str(error.value)
        assert "no environment was changed" in message or "actions must" in message \
            or "one action per environment" in message, (label, message)
        if label in ("out of range", "not allowed"):
            assert "env 1" in message and str(int(cases[label][1][1])) in message, message
        for key, value in snapshot(obs).items():
            assert np.array_equal(value, before[key]), (label, key)
    # After all that, the environments play on exactly as a fresh pair does.
    fresh = tsrl.DispatchEnv(city, num_envs=2, seed=4)
    fresh_obs, _ = fresh.reset()
    _, r1, _, _, _ = env.step(good)
    _, r2, _, _, _ = fresh.step(tsrl.heuristic("SFG")(fresh_obs))
    assert np.array_equal(r1, r2)


def test_config_and_data_errors_carry_the_clis_message(city_dir, tmp_path):
    with pytest.raises(ValueError) as error:
        tsrl.config("hangzhou", overrides=["uav.bogus=3"])
    cli = run_tsrl("config", "--set", "uav.bogus=3", check=False)
    assert str(error.value) in cli.stderr
    assert "uav.bogus" in str(error.value)
    bad = tmp_path / "bad.yaml"
    bad.write_text("uav:\n  count: many\n")
    with pytest.raises(ValueError) as error:
        tsrl.config(str(bad))
    assert "bad.yaml" in str(error.value) and "uav.count" in str(error.value)
    with pytest.raises(ValueError, match="not a city folder"):
        tsrl.load_city(str(tmp_path))
    city = tsrl.load_city(city_dir)
    with pytest.raises(ValueError, match="speed"):
        tsrl.DispatchEnv(city, speed="warp")
    with pytest.raises(ValueError, match="no such day"):
        tsrl.DispatchEnv(city, episodes=[("1999-01-01", 0)])
    with pytest.raises(ValueError, match="learned"):
        tsrl.DispatchEnv(city, speed="learned")
    with pytest.raises(ValueError):
        tsrl.DispatchEnv(city, split="holdout")
    with pytest.raises(ValueError):
        tsrl.heuristic("TSRL")
    with pytest.raises(ValueError, match="obs has no"):
        tsrl.heuristic("SFG")({"uav_mask": np.zeros((1, 2))})
    obs, _ = tsrl.DispatchEnv(city).reset()
    with pytest.raises(ValueError, match="shapes"):
        tsrl.heuristic("SFG")({**obs, "carrying": np.zeros((1, 1), dtype=bool)})
    with pytest.raises(ValueError):
        tsrl.evaluate(tsrl.heuristic("SFG"), city, baselines=["NoSuchMethod"], days=1)


def test_garbage_actions_raise_value_error_and_never_crash_the_interpreter(city):
    env = tsrl.DispatchEnv(city, num_envs=2, seed=8)
    with pytest.raises(ValueError, match="reset"):
        env.step([[], []])  # before reset
    with pytest.raises(ValueError, match="reset"):
        env._env.step_randomly(1)
    obs, _ = env.reset()
    before = snapshot(obs)
    garbage = [None, 3, [None, None], [[], [[]]], [("a", "b"), (0, 0)], {"uav": 0},
               np.array([[2**40, 0], [0, 0]]), np.array([[0, 0], [0, 0]], dtype=np.uint8)[:, :1],
               np.array([[0, 2**64 - 1], [0, 0]], dtype=np.uint64), [(2**63, 0), (0, -1)],
               [np.int32(0), np.int64(-1)], [[(0, -1)] * 1000, (0, -1)], [(True, 0), (0, -1)]]
    for actions in garbage:
        with pytest.raises(ValueError):
            env.step(actions)
        for key, value in snapshot(obs).items():
            assert np.array_equal(value, before[key]), (repr(actions), key)
    # Still usable, and where a fresh environment is.
    fresh = tsrl.DispatchEnv(city, num_envs=2, seed=8)
    fresh_obs, _ = fresh.reset()
    sfg = tsrl.heuristic("SFG")
    for _ in range(10):
        obs, r1, _, _, _ = env.step(sfg(obs))
        fresh_obs, r2, _, _, _ = fresh.step(sfg(fresh_obs))
        assert np.array_equal(r1, r2)


def test_per_env_arrays_are_new_each_step_and_reset_goes_on_drawing(city):
    env = tsrl.DispatchEnv(city, num_envs=3, seed=1)
    obs, info = env.reset()
    seeds = info["episode_seed"].copy()
    sfg = tsrl.heuristic("SFG")
    obs, r1, t1, _, i1 = env.step(sfg(obs))
    kept = r1.copy(), i1["profit"].copy()
    obs, r2, t2, _, i2 = env.step(sfg(obs))
    assert r1 is not r2 and np.array_equal(r1, kept[0])
    assert np.array_equal(i1["profit"], kept[1])
    # Without a seed, reset draws new days (Gymnasium's rule); with one it starts over.
    _, again = env.reset()
    assert not np.array_equal(again["episode_seed"], seeds)
    _, over = env.reset(seed=1)
    assert np.array_equal(over["episode_seed"], seeds)


def test_one_env_stepped_from_two_threads_is_refused(city):
    import threading
    env = tsrl.DispatchEnv(city, num_envs=8, seed=1)
    obs, _ = env.reset()
    started = threading.Event()

    def long_run():
        started.set()
        env._env.step_randomly(3000)

    worker = threading.Thread(target=long_run)
    worker.start()
    started.wait()
    import time
    time.sleep(0.05)
    try:
        with pytest.raises(RuntimeError, match="another thread"):
            env.step(tsrl.heuristic("SFG")(obs))
    finally:
        worker.join()


def test_evaluate_refuses_a_name_taken_empty_seeds_and_negative_days(city):
    sfg = tsrl.heuristic("SFG")
    with pytest.raises(ValueError, match="already"):
        tsrl.evaluate(sfg, city, baselines=["SFG"], name="sfg", days=1)
    with pytest.raises(ValueError, match="seed"):
        tsrl.evaluate(sfg, city, seeds=[], days=1)
    with pytest.raises(ValueError, match="days"):
        tsrl.evaluate(sfg, city, days=-1)


if __name__ == "__main__":
    sys.exit(pytest.main([__file__, "-q"]))

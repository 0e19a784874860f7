"""The Python module `tsrl` (docs/python.md) against the CLI it mirrors, on a small synthetic
city made by the built `tsrl`. Run by ctest (python.*) with PYTHONPATH=build/python and
TSRL_BUILD=build; by hand: PYTHONPATH=build/python TSRL_BUILD=build python3 -m pytest tests/python
"""

import copy
import os
import shutil
import sys

import numpy as np
import pytest

import tsrl

from tsrl_testing import TASKS, UAVS, make_city, read_csv, run_tsrl, untrained_deco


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
    low, models = untrained_deco(city_dir, str(tmp_path))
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
    import time
    env = tsrl.DispatchEnv(city, num_envs=8, seed=1)
    obs, _ = env.reset()
    worker = threading.Thread(target=lambda: env._env.step_randomly(3000))
    worker.start()
    try:
        # A wrong-shaped action: refused as busy while the worker steps, else refused as wrong
        # (and nothing stepped), so polling until "busy" cannot race the worker.
        deadline = time.monotonic() + 10
        refused_as_busy = False
        while not refused_as_busy and worker.is_alive() and time.monotonic() < deadline:
            try:
                env.step(np.zeros((1, 2), np.int64))
            except RuntimeError as error:
                assert "another thread" in str(error)
                refused_as_busy = True
            except ValueError:
                time.sleep(0.001)
        assert refused_as_busy
    finally:
        worker.join()


def test_an_observation_array_cannot_be_resized_under_the_environments(city):
    # ndarray.resize(refcheck=False) on an array that owned the environments' memory freed it,
    # and the next step wrote into freed memory (a segfault, found by probing). The arrays
    # handed out are views, which numpy refuses to resize.
    env = tsrl.DispatchEnv(city, num_envs=2, seed=3)
    obs, _ = env.reset()
    sfg = tsrl.heuristic("SFG")
    for key in tsrl.OBSERVATION_KEYS:
        with pytest.raises(ValueError, match="does not own its data"):
            obs[key].resize((10**6,), refcheck=False)
    fresh = tsrl.DispatchEnv(city, num_envs=2, seed=3)
    fresh_obs, _ = fresh.reset()
    for _ in range(20):
        obs, r1, _, _, _ = env.step(sfg(obs))
        fresh_obs, r2, _, _, _ = fresh.step(sfg(fresh_obs))
        assert np.array_equal(r1, r2) and np.array_equal(obs["uav"], fresh_obs["uav"])


def test_actions_that_only_look_like_integers_are_refused_naming_the_env(city):
    env = tsrl.DispatchEnv(city, num_envs=2, seed=5)
    obs, _ = env.reset()
    valid = [tuple(int(x) for x in pair) for pair in tsrl.heuristic("SFG")(obs)]
    cases = {
        "numpy bools": [(np.True_, np.False_), valid[1]],
        "bytes": [b"\x00\x00", valid[1]],
        "three entries": [valid[0], (0, 1, 2)],
        "strings": [("0", "1"), valid[1]],
    }
    for label, actions in cases.items():
        with pytest.raises(ValueError, match=r"env [01]: action") as error:
            env.step(actions)
        assert ("env 1" in str(error.value)) == (label == "three entries"), (label, error.value)
    with pytest.raises(ValueError, match=r"\(0, 18446744073709551615\) has an index out of range"):
        env.step(np.array([[0, 2**64 - 1], valid[1]], np.uint64))

    class Interrupting:  # an exception of the user's own in __index__ is theirs to see
        def __index__(self):
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        env.step([(Interrupting(), 0), valid[1]])
    # 0-d integer arrays are integers: the pair is taken.
    zero_d = [(np.array(valid[0][0]), np.array(valid[0][1])), valid[1]]
    fresh = tsrl.DispatchEnv(city, num_envs=2, seed=5)
    fresh.reset()
    _, r1, _, _, _ = env.step(zero_d)
    _, r2, _, _, _ = fresh.step(valid)
    assert np.array_equal(r1, r2)


def test_integer_arguments_are_checked_not_truncated(city):
    env = tsrl.DispatchEnv(city, num_envs=1, seed=0)
    for seed, message in ((1.5, "must be an integer"), ("7", "must be an integer"),
                          (True, "must be an integer"), (2**64, r"must be in \[0, "),
                          (-1, r"must be in \[0, ")):
        with pytest.raises(ValueError, match="reset: the seed " + message):
            env.reset(seed=seed)
    for kwargs, message in (({"num_envs": 2.7}, "num_envs must be an integer"),
                            ({"num_envs": 10**9}, r"num_envs must be in \[1, 100000\]"),
                            ({"threads": 10**6}, r"threads must be in \[1, 256\]"),
                            ({"seed": 2**64}, r"seed must be in \[0, "),
                            ({"episodes": [("2022-05-01", 0.5)]}, "seed must be an integer")):
        with pytest.raises(ValueError, match=message):
            tsrl.DispatchEnv(city, **kwargs)
    with pytest.raises(ValueError, match=r"seed must be in \[0, "):
        tsrl.heuristic("Random", seed=-1)
    env.close()
    with pytest.raises(ValueError, match="closed"):
        env.step([[]])


def test_a_heuristic_names_the_observation_key_it_cannot_read(city):
    env = tsrl.DispatchEnv(city, num_envs=2, seed=0)
    obs, _ = env.reset()
    sfg = tsrl.heuristic("SFG")
    for bad in ([[1, 2], [3]], None, "mask"):
        with pytest.raises(ValueError, match=r"heuristic: obs\['uav_mask'\] is not a numeric"):
            sfg({**obs, "uav_mask": bad})
    empty = {k: v[:0] for k, v in obs.items()}
    assert sfg(empty).shape == (0, 2)
    assert tsrl.random_valid_actions(empty, np.random.default_rng(0)).shape == (0, 2)


def counted_sfg():
    """SFG as a policy that counts its calls: (policy, calls), a list of one entry per call."""
    calls = []
    sfg = tsrl.heuristic("SFG")

    def policy(obs):
        calls.append(1)
        return sfg(obs)

    return policy, calls


def test_evaluate_checks_its_methods_before_the_policy_plays(city, tmp_path):
    policy, calls = counted_sfg()

    with pytest.raises(ValueError, match="unknown method 'nope'"):
        tsrl.evaluate(policy, city, baselines=["nope"], days=1)
    with pytest.raises(ValueError, match="DECO needs a trained dispatcher"):
        tsrl.evaluate(policy, city, baselines=["DECO"], days=1)
    with pytest.raises(ValueError, match="exists and is not a folder"):
        tsrl.evaluate(policy, city, days=1, out=__file__)
    for name in ("SFG ", " sfg", "S_FG", "wo-sd", "", " - "):
        with pytest.raises(ValueError, match="name"):
            tsrl.evaluate(policy, city, baselines=["SFG"], days=1, name=name)
    with pytest.raises(ValueError, match="at least one fleet size"):
        tsrl.evaluate(policy, city, days=1, uavs=[])
    assert calls == []
    # A lone string is one name and repeated fleet sizes and seeds are played once, as in eval.
    out = tmp_path / "eval"
    rows = tsrl.evaluate(policy, city, baselines="SFG", days=1, uavs=[5, 5], seeds=[0, 0],
                         out=out)
    assert [(r["method"], r["uavs"]) for r in rows] == [("SFG", 5), ("policy", 5)]
    results = read_csv(out / "results.csv")
    assert len(results) == 2 * len(city.days("test")[:1])


def test_ctrl_c_stops_evaluate_while_tsrl_evaluates_its_methods(city, tmp_path, monkeypatch):
    import signal
    import threading
    import time
    # Every baseline episode made 100 ms longer (fault injection), so the C++ part lasts seconds.
    monkeypatch.setenv("TSRL_FAULT_INJECT", "stall-episodes:100")
    evaluate = tsrl._tsrl.evaluate
    sent = []

    timers = []

    def evaluate_then_interrupt(*args):
        def interrupt():
            sent.append(time.monotonic())
            os.kill(os.getpid(), signal.SIGINT)
        timers.append(threading.Timer(0.3, interrupt))
        timers[-1].start()
        return evaluate(*args)

    monkeypatch.setattr(tsrl._tsrl, "evaluate", evaluate_then_interrupt)
    out = tmp_path / "eval"
    try:
        with pytest.raises(KeyboardInterrupt):
            tsrl.evaluate(tsrl.heuristic("SFG"), city, baselines=["SFG", "DFG", "Random"],
                          uavs=[5, 6], seeds=[0, 1, 2], out=out)
    finally:  # a signal must not outlive this test and stop the session
        for timer in timers:
            timer.cancel()
            timer.join()
    assert len(sent) == 1  # the signal came while tsrl played the methods
    assert time.monotonic() - sent[0] < 2.0  # 0.1 s polling and one episode, not the rest
    assert not (out / "summary.csv").exists()
    assert (out / "last-failed-run").is_dir()
    # The interrupt is over: the next evaluation runs to its end.
    monkeypatch.delenv("TSRL_FAULT_INJECT")
    monkeypatch.setattr(tsrl._tsrl, "evaluate", evaluate)
    rows = tsrl.evaluate(tsrl.heuristic("SFG"), city, baselines=["SFG"], days=1)
    assert [r["method"] for r in rows] == ["SFG", "policy"]


def test_evaluate_refuses_a_name_with_a_control_character_before_the_policy_plays(city):
    policy, calls = counted_sfg()

    for name in ("my\npolicy", "my\rpolicy", "tab\there", "\x1b[31mred", "next\x85line",
                 "para\u2029graph"):
        with pytest.raises(ValueError, match="name .* has a control character"):
            tsrl.evaluate(policy, city, days=1, name=name)
    assert calls == []


def test_evaluate_plays_the_methods_on_the_city_its_policy_played(city_dir, tmp_path):
    # The folder is replaced by another valid city (other orders, the same days) while the
    # policy plays: SFG from Python and SFG must still play the same episodes (Δ exactly 0),
    # where the methods used to read the folder again and play the new city.
    folder, other = str(tmp_path / "city"), str(tmp_path / "other")
    shutil.copytree(city_dir, folder)
    make_city(other, ["data.orders_per_day=120", "data.seed=7"])
    sfg = tsrl.heuristic("SFG")

    def policy(obs):
        if os.path.isdir(other):
            shutil.rmtree(folder)
            shutil.move(other, folder)
        return sfg(obs)

    rows = tsrl.evaluate(policy, folder, baselines=["SFG"], seeds=[0, 1], days=2,
                         name="SFG from Python")
    assert not os.path.isdir(other)  # the policy did replace the folder
    by_name = {r["method"]: r for r in rows}
    assert by_name["SFG from Python"]["profit_mean"] == by_name["SFG"]["profit_mean"]
    assert by_name["SFG from Python"]["delta_vs_best_baseline"] == 0


def test_a_seed_entry_under_models_that_is_no_run_raises_value_error_naming_it(city, tmp_path):
    deco = tmp_path / "models" / "deco"
    deco.mkdir(parents=True)
    os.symlink("seed-2", deco / "seed-2")  # a link to itself
    with pytest.raises(ValueError, match="seed-2 cannot be read .*symbolic links"):
        tsrl.evaluate(tsrl.heuristic("SFG"), city, baselines=["SFG", "DECO"],
                      models=tmp_path / "models", days=1)
    os.remove(deco / "seed-2")
    (deco / "seed-2").write_text("notes\n")
    with pytest.raises(ValueError, match="seed-2 is not a folder"):
        tsrl.evaluate(tsrl.heuristic("SFG"), city, baselines=["SFG", "DECO"],
                      models=tmp_path / "models", days=1)


def test_an_out_folder_of_another_command_or_a_user_is_refused_naming_out_early(
        city, city_dir, tmp_path):
    policy, calls = counted_sfg()

    user = tmp_path / "user"
    user.mkdir()
    (user / "notes.txt").write_text("mine\n")
    for out in (user, city_dir):
        with pytest.raises(ValueError, match="choose another out=$"):
            tsrl.evaluate(policy, city, days=1, out=out)
    assert calls == []
    assert os.listdir(user) == ["notes.txt"]


def test_a_dispatch_env_is_not_copied_into_an_alias(city):
    env = tsrl.DispatchEnv(city, num_envs=2, seed=0)
    for make_copy in (copy.copy, copy.deepcopy):
        with pytest.raises(TypeError, match="cannot be copied: the copy would step the same "
                                            "environments"):
            make_copy(env)


def test_masked_actions_are_refused_naming_the_env_and_change_nothing(city):
    env = tsrl.DispatchEnv(city, num_envs=2, seed=0)
    obs, _ = env.reset()
    before = snapshot(obs)
    actions = tsrl.heuristic("SFG")(obs)
    with pytest.raises(ValueError, match="actions is a masked array .* mask would be ignored"):
        env.step(np.ma.array(actions, mask=[[False, False], [True, True]]))
    with pytest.raises(ValueError, match="env 1: action is a masked array"):
        env.step([actions[0], np.ma.array(actions[1], mask=[False, False])])
    for key, value in snapshot(obs).items():
        assert np.array_equal(value, before[key]), key
    env.step(actions)  # the plain array is taken


def test_an_empty_episode_list_is_refused_not_read_as_none(city):
    with pytest.raises(ValueError, match="episodes is empty"):
        tsrl.DispatchEnv(city, episodes=[])
    with pytest.raises(ValueError, match="episodes is empty"):
        tsrl.DispatchEnv(city, episodes=iter(()))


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

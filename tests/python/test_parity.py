"""Parity of `tsrl` (docs/python.md) with the CLI, and DispatchEnv's promises checked by
behaviour: each test names what a user relies on and says what breakage it catches. A small
synthetic city made by the built `tsrl`, as in test_tsrl.py. Run by ctest (python.*) with
PYTHONPATH=build/python and TSRL_BUILD=build; by hand:
PYTHONPATH=build/python TSRL_BUILD=build python3 -m pytest tests/python/test_parity.py
"""

import math
import os
import re
import sys

import numpy as np
import pytest

import tsrl

from tsrl_testing import TASKS, UAVS, read_csv, run_tsrl, untrained_deco

# Student's t, two-sided 95 %, for the paired interval (lib/core/eval/paired.cpp's table).
T975 = {1: 12.706, 2: 4.303, 3: 3.182, 4: 2.776, 5: 2.571, 6: 2.447, 7: 2.365}


def episodes_of(rows, method):
    """{(uavs, date, seed): row} of one method's results.csv rows; each episode once."""
    out = {}
    for r in rows:
        if r["method"] == method:
            key = (int(r["uavs"]), r["date"], int(r["seed"]))
            assert key not in out, ("episode twice in results.csv", method, key)
            out[key] = r
    return out


def paired_vs(ref, other):
    """The documented statistic of `other` against the reference `ref`, recomputed by hand from
    per-episode profits (dicts episode -> profit, same episodes): Δ = mean of the paired
    differences / ref's mean, its paired Student-t 95 % interval over the same denominator, and
    p_improve = share of episodes `other` beats `ref` (ties half)."""
    assert set(ref) == set(other)
    keys = sorted(ref)
    a = [ref[k] for k in keys]
    b = [other[k] for k in keys]
    n = len(keys)
    mean_a = sum(a) / n
    diffs = [y - x for x, y in zip(a, b)]
    delta = sum(diffs) / n
    sd = math.sqrt(sum((d - delta) ** 2 for d in diffs) / (n - 1))
    half = T975[n - 1] * sd / math.sqrt(n)
    wins = sum(1.0 if y > x else 0.5 if y == x else 0.0 for x, y in zip(a, b))
    return {"delta_vs_best_baseline": delta / mean_a, "delta_ci_low": (delta - half) / mean_a,
            "delta_ci_high": (delta + half) / mean_a, "p_improve": wins / n}


DELTA_COLUMNS = ("delta_vs_best_baseline", "delta_ci_low", "delta_ci_high", "p_improve")


# --- 1. a Python policy gets the CLI's numbers ---------------------------------------------


def test_a_python_policy_gets_the_paired_statistics_tsrl_eval_gives_the_same_method(
        city, city_dir, tmp_path):
    """DFG played from Python as a policy, against SFG, has DFG's numbers from `tsrl eval`.

    Catches: the policy flying other episodes or another fleet size than the CLI (per-episode
    profits differ), its rows being paired with the wrong baseline rows or fleet (Δ differs
    from the hand recomputation), a wrong Δ/interval/p_improve formula or denominator in the
    Python path, and summary.csv columns written differently from the CLI's."""
    fleets, seeds = [5, 4], [0, 1]
    py = str(tmp_path / "py")
    rows = tsrl.evaluate(tsrl.heuristic("DFG"), city, baselines=["SFG"], uavs=fleets,
                         seeds=seeds, days=3, name="dfg-from-python", out=py)
    cli = str(tmp_path / "cli")
    run_tsrl("eval", "--data", city_dir, "--baseline", "SFG,DFG", "--uavs", "5,4", "--seeds",
             "0,1", "--days", "3", "--out", cli)
    py_results = read_csv(os.path.join(py, "results.csv"))
    cli_results = read_csv(os.path.join(cli, "results.csv"))
    mine = episodes_of(py_results, "dfg-from-python")
    theirs = episodes_of(cli_results, "DFG")
    dates = city.days("test")[:3]  # the synthetic city has fewer than 3 test days: both clamp
    assert set(mine) == {(n, d, s) for n in fleets for d in dates for s in seeds}
    assert set(theirs) == set(mine)
    # Per episode, the policy's profit (and the rest of the metrics) is DFG's, to the CSV digit.
    skip = {"method", "decision_ms_p50", "decision_ms_p99"}
    for key in sorted(mine):
        for column in mine[key]:
            if column not in skip:
                assert mine[key][column] == theirs[key][column], (key, column)
    # SFG, the baseline both sides compare with, is the same on both sides.
    py_sfg, cli_sfg = episodes_of(py_results, "SFG"), episodes_of(cli_results, "SFG")
    assert {k: r["profit"] for k, r in py_sfg.items()} == \
        {k: r["profit"] for k, r in cli_sfg.items()}

    by_method = {}
    for r in rows:
        by_method.setdefault(r["method"], {})[r["uavs"]] = r
    assert set(by_method) == {"SFG", "dfg-from-python"}
    cli_summary = {(r["method"], int(r["uavs"])): r
                   for r in read_csv(os.path.join(cli, "summary.csv"))}
    py_summary = {(r["method"], int(r["uavs"])): r
                  for r in read_csv(os.path.join(py, "summary.csv"))}
    exact_checked = 0
    for n in fleets:
        row = by_method["dfg-from-python"][n]
        assert by_method["SFG"][n]["delta_vs_best_baseline"] is None  # the best baseline
        assert "%.4f" % row["profit_mean"] == cli_summary[("DFG", n)]["profit_mean"]
        # The CLI side has SFG and DFG as baselines, so its "best baseline" may be DFG itself;
        # the Δ vs SFG is recomputed from the CLI's per-episode rows, by the documented formula.
        ref = {k: float(r["profit"]) for k, r in cli_sfg.items() if k[0] == n}
        other = {k: float(r["profit"]) for k, r in theirs.items() if k[0] == n}
        expected = paired_vs(ref, other)
        for column in DELTA_COLUMNS:
            # 1e-7: the CSV's profits have 4 decimals on profits of ~10^3-10^4.
            assert row[column] == pytest.approx(expected[column], abs=1e-7), (n, column)
        assert row["p_improve"] == expected["p_improve"]  # a count of episodes: exact
        # Where SFG is also the CLI's best baseline, DFG's own summary row holds the same Δ:
        # then the two summary.csv rows must agree to the character.
        if float(cli_summary[("SFG", n)]["profit_mean"]) > \
                float(cli_summary[("DFG", n)]["profit_mean"]):
            exact_checked += 1
            for column in DELTA_COLUMNS + ("p_improve_low", "p_improve_high", "delta_interval",
                                           "profit_mean", "profit_std", "profit_iqm"):
                assert py_summary[("dfg-from-python", n)][column] == \
                    cli_summary[("DFG", n)][column], (n, column)
    # On this city SFG beats DFG at both fleet sizes, so the character-exact check ran; if the
    # data changes so that it never runs, this says so rather than passing on the recompute alone.
    assert exact_checked >= 1


# --- 2. a learned baseline through tsrl.evaluate -------------------------------------------


def test_a_learned_baseline_through_evaluate_flies_as_tsrl_eval_and_on_the_policys_episodes(
        city, city_dir, tmp_path):
    """DECO (an untrained model: random weights, as init-model makes it) as a baseline of
    tsrl.evaluate plays every episode exactly as `tsrl eval --baseline DECO --models DIR`.

    Catches: `models`/`low` not reaching the learned baseline (another or no model is flown),
    the learned baseline being flown on other (fleet, day, seed) episodes than the policy (the
    paired Δ would then be over fewer or mismatched episodes), and the policy's Δ not being
    paired with the learned baseline's rows."""
    low, models = untrained_deco(city_dir, str(tmp_path))
    fleets, seeds = [5, 4], [0, 1]
    py, cli = str(tmp_path / "py"), str(tmp_path / "cli")
    rows = tsrl.evaluate(tsrl.heuristic("SFG"), city, baselines=["DECO"], models=models,
                         low=low, uavs=fleets, seeds=seeds, days=2, name="sfg-policy", out=py)
    run_tsrl("eval", "--data", city_dir, "--baseline", "DECO", "--models", models, "--low", low,
             "--uavs", "5,4", "--seeds", "0,1", "--days", "2", "--out", cli)
    py_results = read_csv(os.path.join(py, "results.csv"))
    mine = episodes_of(py_results, "DECO")
    theirs = episodes_of(read_csv(os.path.join(cli, "results.csv")), "DECO")
    dates = city.days("test")[:2]
    expected = {(n, d, s) for n in fleets for d in dates for s in seeds}
    assert set(mine) == set(theirs) == expected
    for key in sorted(mine):
        for column in mine[key]:
            if not column.startswith("decision_ms"):
                assert mine[key][column] == theirs[key][column], (key, column)
    assert {r["train_seed"] for r in mine.values()} == {"0"}  # a trained run, as the CLI has
    # The policy's episodes are the learned baseline's, one for one.
    policy = episodes_of(py_results, "sfg-policy")
    assert set(policy) == set(mine)
    # And its Δ is paired against DECO over them (DECO is the only, so the best, baseline).
    for n in fleets:
        (row,) = [r for r in rows if r["method"] == "sfg-policy" and r["uavs"] == n]
        ref = {k: float(r["profit"]) for k, r in mine.items() if k[0] == n}
        other = {k: float(r["profit"]) for k, r in policy.items() if k[0] == n}
        want = paired_vs(ref, other)
        for column in DELTA_COLUMNS:
            assert row[column] == pytest.approx(want[column], abs=1e-6), (n, column)


# --- 3. a refused step changes nothing ------------------------------------------------------


def valid_pairs(obs, e):
    """(uav, task) pairs with a real task that env e's pair_mask allows, in index order."""
    us, js = np.nonzero(obs["pair_mask"][e][:, 1:])
    return [(int(u), int(j)) for u, j in zip(us, js)]


def two_decisions(obs, e):
    """A valid list of two decisions for env e: two UAVs taking two different tasks (the
    second decision is untouched by the first: another UAV, another task)."""
    pairs = valid_pairs(obs, e)
    u, j = pairs[0]
    for u2, j2 in pairs:
        if u2 != u and j2 != j:
            return [(u, j), (u2, j2)]
    raise AssertionError("env %d has no two UAVs with two different valid tasks" % e)


def record(obs, reward, terminated, info):
    return ({k: v.copy() for k, v in obs.items()}, reward.copy(), terminated.copy(),
            info["profit"].copy(), [sorted(f.items()) for f in info["final"]])


def assert_same_step(a, b, step):
    obs_a, reward_a, term_a, profit_a, final_a = a
    obs_b, reward_b, term_b, profit_b, final_b = b
    assert np.array_equal(reward_a, reward_b), ("reward", step)
    assert np.array_equal(profit_a, profit_b), ("profit", step)
    assert np.array_equal(term_a, term_b), ("terminated", step)
    assert final_a == final_b, ("final", step)
    for key in tsrl.OBSERVATION_KEYS:
        assert np.array_equal(obs_a[key], obs_b[key]), (key, step)


def test_a_refused_step_changes_no_environment_as_its_twin_shows(city):
    """Refused calls (an out-of-range task, one task twice in a list, a valid list beside a
    refused one) raise ValueError naming the environment; afterwards the environment plays on
    exactly as a twin that never saw them, step by step, for 100 SFG steps.

    Catches: a refusal that leaves a partly applied list in place (the valid lists of the other
    environments, or the first decision of the refused list, not undone), an undo that restores
    the simulator but not everything the next step depends on (random streams, reward meter,
    speed controller, masks), and a message naming the wrong environment."""
    bad = tsrl.DispatchEnv(city, num_envs=3, seed=21)
    twin = tsrl.DispatchEnv(city, num_envs=3, seed=21)
    obs, _ = bad.reset()
    twin_obs, _ = twin.reset()
    lists = [two_decisions(obs, e) for e in range(3)]  # each applied and undone when refused
    u1 = lists[1][0][0]
    # (a) env 1: a task index one past the last (the boundary), beside valid lists.
    with pytest.raises(ValueError) as error:
        bad.step([lists[0], (u1, TASKS), lists[2]])
    assert re.match(r"env 1: .*out of range.*no environment was changed", str(error.value)), \
        str(error.value)
    # (b) env 2: a list of two decisions (by two UAVs) taking the same task.
    (u, j), (u2, _) = lists[2]
    with pytest.raises(ValueError) as error:
        bad.step([lists[0], lists[1], [(u, j), (u2, j)]])
    assert re.match(r"env 2: decision 1 \(%d, %d\) refused.*no environment was changed"
                    % (u2, j), str(error.value)), str(error.value)
    # (c) env 0: a valid list; env 1: a list whose second decision is refused (a UAV index
    # one past the last); env 2: a valid pair.
    with pytest.raises(ValueError) as error:
        bad.step([lists[0], [lists[1][0], (UAVS, -1)], lists[2][0]])
    assert re.match(r"env 1: decision 1 .*no environment was changed", str(error.value)), \
        str(error.value)
    # The refused calls wrote nothing into the observation buffers either.
    for key in tsrl.OBSERVATION_KEYS:
        assert np.array_equal(obs[key], twin_obs[key]), key
    # Both twins now take the same valid steps: the lists first, then SFG.
    sfg = tsrl.heuristic("SFG")
    a = record(*_step(bad, lists))
    b = record(*_step(twin, lists))
    assert_same_step(a, b, 0)
    finals = 0
    for step in range(1, 100):
        actions = sfg(obs)
        assert np.array_equal(actions, sfg(twin_obs))
        a = record(*_step(bad, actions))
        b = record(*_step(twin, actions))
        assert_same_step(a, b, step)
        finals += len(a[4])
    assert finals >= 3  # the comparison crossed day ends (auto-resets) too


def _step(env, actions):
    obs, reward, terminated, _, info = env.step(actions)
    return obs, reward, terminated, info


def test_a_task_taken_in_an_earlier_step_is_refused_when_offered_again(city):
    """A task assigned at step t is no longer open at step t + 1 (pair_mask offers it to no
    UAV), and an action giving it to another valid UAV then raises ValueError naming the
    environment and the task.

    Catches: a check of taken tasks only within one call's list (duplicates), a task_mask that
    does not see assignments made in earlier steps, and a step that silently accepts a pair
    the masks refuse (the task would be sensed twice, breaking constraint C5)."""
    env = tsrl.DispatchEnv(city, num_envs=3, seed=11)
    obs, info = env.reset()
    sfg = tsrl.heuristic("SFG")
    for _ in range(200):
        actions = sfg(obs)
        sensed = info["sensing_profit"].copy()
        obs, _, terminated, _, info = env.step(actions)
        for e in range(3):
            u, j = (int(x) for x in actions[e])
            others = [v for v in np.flatnonzero(obs["uav_mask"][e]) if v != u]
            # Still taken (not done: no sensing profit in the step; not expired: its window is
            # open), and there is another UAV that could be given something.
            closes_in = obs["task"][e, j, tsrl.TASK_COLUMNS.index("closes_in")]
            if j < 0 or terminated[e] or obs["task_mask"][e, j] or not others \
                    or info["sensing_profit"][e] != sensed[e] or closes_in <= 0:
                continue
            assert not obs["pair_mask"][e, :, j + 1].any()  # offered to no UAV
            offer = sfg(obs)
            offer[e] = (int(others[0]), j)
            with pytest.raises(ValueError) as error:
                env.step(offer)
            message = str(error.value)
            assert message.startswith("env %d: action (%d, %d) refused: task %d is not open"
                                      % (e, int(others[0]), j, j)), message
            # The same task offered to the UAV that took it is refused too.
            offer[e] = (u, j)
            with pytest.raises(ValueError, match="env %d: " % e):
                env.step(offer)
            return
    raise AssertionError("no task stayed taken after its step in 200 steps")


# --- 4. threads ------------------------------------------------------------------------------


def play_traced(env, steps, rng_seed):
    rng = np.random.default_rng(rng_seed)
    obs, info = env.reset()
    trace = [({k: v.copy() for k, v in obs.items()}, None, None, info["profit"].copy(), [])]
    for _ in range(steps):
        obs, reward, terminated, _, info = env.step(tsrl.random_valid_actions(obs, rng))
        trace.append(record(obs, reward, terminated, info))
    return trace


def test_thread_counts_one_two_and_three_give_identical_observations_rewards_and_j(city):
    """Five environments stepped on 1, 2 and 3 threads (3 does not divide 5) with the same
    random valid actions: every observation array, reward, terminated flag, J and finished
    day is identical at every one of 150 steps.

    Catches: environments sharing state across threads (a shared random stream, scratch buffer
    or speed controller), results written into another environment's rows when the split of 5
    over 3 threads is uneven, and data races in the GIL-free part of step."""
    traces = [play_traced(tsrl.DispatchEnv(city, num_envs=5, seed=13, threads=t), 150, 4)
              for t in (1, 2, 3)]
    one = traces[0]
    for other in traces[1:]:
        obs_a, _, _, profit_a, _ = one[0]
        obs_b, _, _, profit_b, _ = other[0]
        assert np.array_equal(profit_a, profit_b)
        for key in tsrl.OBSERVATION_KEYS:
            assert np.array_equal(obs_a[key], obs_b[key]), key
        for step in range(1, len(one)):
            assert_same_step(one[step], other[step], step)
    # The comparison saw days end and environments differ from each other.
    assert sum(len(s[4]) for s in one[1:]) >= 5
    assert not np.array_equal(one[1][0]["uav"][0], one[1][0]["uav"][1])


# --- 5. rewards add up to J -----------------------------------------------------------------


def test_a_days_rewards_add_up_to_its_j_minus_the_profit_at_its_first_decision(city):
    """With 3 environments whose days end by auto-reset in the middle of the batch, each day's
    rewards sum to the `profit` of its entry in info["final"] minus info["profit"] at the
    day's first decision (the reset or the step whose terminated flag began it).

    Catches: the ending step's reward measured on the new day (or the new day's pre-decision
    profit leaking into it), info["profit"] on an auto-reset step belonging to the old day,
    rewards lost or counted twice at a reset, and a final entry carrying another day's J."""
    n = 3
    env = tsrl.DispatchEnv(city, num_envs=n, seed=17)
    obs, info = env.reset()
    start = info["profit"].copy()
    sums = [0.0] * n
    rng = np.random.default_rng(2)
    checked, mid_batch, nonzero_start = 0, 0, 0
    for _ in range(400):
        obs, reward, terminated, _, info = env.step(tsrl.random_valid_actions(obs, rng))
        for e in range(n):
            sums[e] += float(reward[e])
            if not terminated[e]:
                continue
            # The first final entry of env e is the day it was playing; any further ones are
            # days without a single decision, played through in the same call.
            final = [f for f in info["final"] if f["env"] == e][0]
            assert sums[e] == pytest.approx(final["profit"] - start[e], rel=1e-9, abs=1e-6), \
                (e, final["date"], final["seed"])
            checked += 1
            mid_batch += int(not terminated.all())
            nonzero_start += int(start[e] != 0)
            start[e] = info["profit"][e]  # already the new day's
            sums[e] = 0.0
        if checked >= 12:
            break
    assert checked >= 12 and mid_batch >= 1
    # Some day had profit before its first decision, so "minus the start" is really exercised.
    assert nonzero_start >= 1


if __name__ == "__main__":
    sys.exit(pytest.main([__file__, "-q"]))

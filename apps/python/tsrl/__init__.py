"""tsrl in Python: the delivery-and-sensing simulator as a batched environment, the heuristics,
and `tsrl eval`'s paired statistics for a Python policy (docs/python.md).

    import tsrl
    city = tsrl.load_city("out/hangzhou")              # a folder made by `tsrl preprocess`
    env = tsrl.DispatchEnv(city, num_envs=16, seed=0)
    obs, info = env.reset()
    sfg = tsrl.heuristic("SFG")
    obs, reward, terminated, truncated, info = env.step(sfg(obs))

The observation arrays are the environment's own buffers, overwritten by the next step: copy
what you keep (`obs["uav"].copy()`, or assignment into a rollout buffer, which copies).
"""

import operator
import os
import sys
import tempfile
import time
import unicodedata

import numpy as np

from . import _tsrl
from ._tsrl import Config, City  # noqa: F401  (part of the API)

__version__ = _tsrl.__version__
UAV_COLUMNS = list(_tsrl.UAV_COLUMNS)
TASK_COLUMNS = list(_tsrl.TASK_COLUMNS)
GLOBAL_COLUMNS = list(_tsrl.GLOBAL_COLUMNS)
OBSERVATION_KEYS = ("uav", "task", "global", "uav_mask", "task_mask", "pair_mask",
                    "added_distance_m", "distance_m", "carrying")
NULL_TASK = -1  # the task of the null action: the UAV takes nothing now


def _as_int(value, what, low=None, high=None):
    """An integer argument (a Python or numpy integer, not a bool, float or string), in range."""
    if isinstance(value, (bool, np.bool_)):
        raise ValueError("%s must be an integer, not %r" % (what, value))
    try:
        number = operator.index(value)
    except TypeError:
        raise ValueError("%s must be an integer, not %r" % (what, value)) from None
    if (low is not None and number < low) or (high is not None and number > high):
        bounds = "[%s, %s]" % ("-inf" if low is None else low, "inf" if high is None else high)
        raise ValueError("%s must be in %s, not %d" % (what, bounds, number))
    return number


_SEED_MAX = 2**63 - 1  # seeds are unsigned 64-bit in C++; kept within int64 for numpy's sake


def _as_c_int(value, what):
    """An integer argument that C++ checks the range of: here only that it fits a C int."""
    return _as_int(value, what, -2**31, 2**31 - 1)


def _names(value, what):
    """A list of strings; a lone string is one name, not its characters."""
    if isinstance(value, (str, os.PathLike)):
        return [os.fspath(value)]
    try:
        return [os.fspath(v) if isinstance(v, os.PathLike) else str(v) for v in value]
    except TypeError:
        raise ValueError("%s must be a list of strings, not %r" % (what, value)) from None


def _one_line(text, what):
    """`text` as a name in tables and CSV rows: refused with a control character (a line break
    would split its row, a tab or an escape garble the table)."""
    for k, c in enumerate(text):
        if unicodedata.category(c) in ("Cc", "Zl", "Zp"):
            raise ValueError("%s %r has a control character at position %d (%r): give a name on "
                             "one line without control characters" % (what, text, k + 1, c))
    return text


def _unique(values, what):
    """`values` without repeats, in order; repeats are warned about, as the CLI does."""
    out = []
    for v in values:
        if v not in out:
            out.append(v)
    if len(out) < len(values):
        sys.stderr.write("tsrl.evaluate: %s lists a value twice: each is used once\n" % what)
    return out


def load_city(path):
    """A processed city folder (`tsrl preprocess`, or `tsrl preprocess --synthetic`)."""
    return _tsrl.load_city(os.fspath(path))


def config(preset_or_file=None, overrides=(), city=None):
    """A resolved config, as the CLI resolves `--config PRESET_OR_FILE --set KEY=VALUE ...`.

    With `city`, it starts from the city folder's config.yaml as `tsrl eval --data` does;
    otherwise from the default preset. Bad keys or values raise ValueError naming them.
    """
    files = [] if preset_or_file is None else [os.fspath(preset_or_file)]
    return _tsrl.config(files, _names(overrides or (), "overrides"), city)


def _resolve_config(city, cfg, overrides=()):
    base = city.config if cfg is None else cfg
    if isinstance(cfg, (str, os.PathLike)):
        base = config(cfg, city=city)
    if not isinstance(base, Config):
        raise TypeError("config must be a tsrl.Config, a preset name or a file, not %r" % (cfg,))
    overrides = _names(overrides or (), "overrides")
    return base.with_overrides(overrides) if overrides else base


def _episode_list(episodes):
    """(date, seed) pairs, checked; None is [], which the environments read as 'draw days'."""
    if episodes is None:
        return []
    episodes = list(episodes)
    if not episodes:
        raise ValueError("episodes is empty: give at least one (date, seed) pair, or "
                         "episodes=None to draw days from the split")
    out = []
    for k, item in enumerate(episodes):
        try:
            date, seed = item
        except (TypeError, ValueError):
            raise ValueError("episodes[%d] must be a (date, seed) pair, not %r" % (k, item))
        out.append((str(date), _as_int(seed, "episodes[%d]'s seed" % k, 0, _SEED_MAX)))
    return out


class DispatchEnv:
    """`num_envs` days of `city` at once, stopped at every decision of the sensing dispatcher.

    An action per environment is a (uav, task) pair (task -1: the null action), or an ordered
    list of pairs for several decisions in one macro step; `step` also takes an integer array of
    shape (num_envs, 2). Each is checked against the masks; a refused one raises ValueError
    naming the environment and the action, and no environment changes. The reward is ΔJ from
    this decision to the next one; `info` has the shaping terms of train-high
    (`reward_timeout`, `reward_shape`), J and its parts so far, and in `info["final"]` the
    metrics of every day that ended in the step (the environment then starts its next day).
    """

    def __init__(self, city, config=None, split="train", num_envs=1, seed=0, speed="max",
                 low=None, tuned=None, threads=1, episodes=None, overrides=()):
        if isinstance(city, (str, os.PathLike)):
            city = load_city(city)
        self.city = city
        self.config = _resolve_config(city, config, overrides)
        self._env = _tsrl.VectorEnv(city, self.config, str(split),
                                    _as_c_int(num_envs, "num_envs"),
                                    _as_int(seed, "seed", 0, _SEED_MAX), str(speed),
                                    os.fspath(low) if low else "",
                                    os.fspath(tuned) if tuned else "",
                                    _as_c_int(threads, "threads"), _episode_list(episodes))
        self.num_envs = self._env.num_envs
        self.num_uavs = self._env.num_uavs
        self.num_tasks = self._env.num_tasks

    def reset(self, seed=None):
        """Starts every environment on a day: (obs, info)."""
        return self._open().reset(None if seed is None else _as_int(seed, "reset: the seed", 0,
                                                                     _SEED_MAX))

    def step(self, actions):
        """(obs, reward, terminated, truncated, info); a day's end resets that environment."""
        return self._open().step(actions)

    def close(self):
        self._env = None

    # A copy would share the C++ environments and their observation buffers with the original
    # (stepping one steps both): refused rather than handed out as an alias.
    def __copy__(self):
        raise TypeError("a tsrl.DispatchEnv cannot be copied: the copy would step the same "
                        "environments; make another tsrl.DispatchEnv with the same arguments "
                        "(the same seed or episodes play the same days)")

    def __deepcopy__(self, memo):
        return self.__copy__()

    def _open(self):
        if self._env is None:
            raise ValueError("this DispatchEnv is closed")
        return self._env

    def __repr__(self):
        return "<tsrl.DispatchEnv %s x%d, %d UAVs, %d tasks>" % (
            self.city.name, self.num_envs, self.num_uavs, self.num_tasks)


def heuristic(name, seed=0):
    """A heuristic dispatcher (Random, SFG, DFG) as a function of a batch observation that
    returns an action array of shape (num_envs, 2)."""
    return _tsrl.Heuristic(str(name), _as_int(seed, "seed", 0, 2**64 - 1))


def methods():
    """Every method name `evaluate(baselines=...)` accepts."""
    return list(_tsrl.methods())


def _play_policy(policy, name, city, cfg, uavs, episodes, speed, low, tuned, batch, threads):
    """Plays every episode with `policy`; one results row (a dict) per episode."""
    env = DispatchEnv(city, cfg.with_overrides(["uav.count=%d" % uavs]), num_envs=batch,
                      speed=speed, low=low, tuned=tuned, threads=threads, episodes=episodes)
    # Environment e plays episodes e, e + batch, ...: its k-th finished day is e + k * batch.
    finished = [0] * batch
    decision_ms = [[] for _ in range(batch)]
    rows = [None] * len(episodes)

    def take(finals):
        for done in finals:
            e = done["env"]
            k = e + finished[e] * batch
            finished[e] += 1
            if k < len(rows) and rows[k] is None:
                rows[k] = {"uavs": uavs, "date": done["date"], "seed": done["seed"],
                           "metrics": done, "decision_ms": decision_ms[e]}
            decision_ms[e] = []

    progress = _Progress("tsrl.evaluate: %s, %d UAVs" % (name, uavs), len(rows))
    obs, info = env.reset()
    take(info["final"])  # days without a single decision point end in reset
    while any(row is None for row in rows):
        progress.show(sum(row is not None for row in rows))
        t0 = time.perf_counter()
        actions = policy(obs)
        per_env_ms = (time.perf_counter() - t0) * 1000 / batch
        for ms in decision_ms:
            ms.append(per_env_ms)
        obs, _, _, _, info = env.step(actions)
        take(info["final"])
    progress.show(len(rows), final=True)
    return rows


class _Progress:
    """A line on stderr at most every two seconds, as the CLI's progress (TSRL_QUIET=1: none)."""

    def __init__(self, what, total):
        self.what, self.total = what, total
        self.quiet = os.environ.get("TSRL_QUIET", "") not in ("", "0")
        self.start = self.last = time.monotonic()

    def show(self, done, final=False):
        now = time.monotonic()
        if self.quiet or (not final and now - self.last < 2.0):
            return
        self.last = now
        sys.stderr.write("%s: %d/%d episodes, %.0f s\n" % (self.what, done, self.total,
                                                            now - self.start))


def evaluate(policy, city, baselines=("SFG",), models=None, uavs=None, seeds=(0,), split="test",
             days=0, config=None, overrides=(), name="policy", speed="max", low=None,
             tuned=None, out=None, threads=1, batch=16):
    """Plays `policy` (a function of a batch observation returning actions) next to the named
    methods on the same (day, seed) episodes and returns `tsrl eval`'s summary rows as dicts:
    profit_mean, profit_std, delta_vs_best_baseline with its 95 % interval, p_improve, ...

    Learned baselines (TSRL, DECO, ...) are flown from `models` (a `--models` folder); `low`
    is the velocity controller for methods that fly `learned`. With `out`, results.csv,
    summary.csv and runs.csv are written there as `tsrl eval --out` writes them. `speed`,
    `low` and `tuned` choose the speed controller the policy flies with.
    """
    if isinstance(city, (str, os.PathLike)):
        city = load_city(city)
    cfg = _resolve_config(city, config, overrides)
    if uavs is None or isinstance(uavs, (int, np.integer)):
        uavs = [int(cfg["uav.count"]) if uavs is None else uavs]
    fleets = _unique([_as_int(u, "uavs", 1, 1000) for u in uavs], "uavs")
    if not fleets:
        raise ValueError("evaluate needs at least one fleet size (uavs=None: the config's)")
    if isinstance(seeds, (int, np.integer)):
        seeds = [seeds]
    seeds = _unique([_as_int(s, "seeds", 0, _SEED_MAX) for s in seeds], "seeds")
    if not seeds:
        raise ValueError("evaluate needs at least one episode seed")
    days = _as_int(days, "days (0: every day of the split)", 0)
    threads = _as_int(threads, "threads", 1, 256)
    batch = _as_int(batch, "batch", 1, 100_000)
    baselines = _names(baselines, "baselines")
    name = _one_line(str(name), "name")
    # Method names are matched as the registry matches them (case, spaces, "-", "_", "/" and
    # aliases ignored), so "SFG " or "wo-sd" would be a method's row too.
    if not _tsrl.name_key(name):
        raise ValueError("name %r is empty as a method name" % name)
    if _tsrl.is_method_name(name) or _tsrl.name_key(name) in map(_tsrl.name_key, baselines):
        raise ValueError("name %r is already a method's name; give the policy another" % name)
    if out is not None and os.path.exists(out) and not os.path.isdir(out):
        raise ValueError("out: '%s' exists and is not a folder" % os.fspath(out))
    low_dir = os.fspath(low) if low else ""
    tuned_dir = os.fspath(tuned) if tuned else ""
    models_dir = os.fspath(models) if models else ""
    # The methods are checked now, not after the policy has played every episode.
    _tsrl.check_evaluate(city, cfg, baselines, models_dir, low_dir, tuned_dir,
                         "" if out is None else os.fspath(out))
    dates = city.days(split)
    if days:
        dates = dates[:days]
    if not dates:
        raise ValueError("%s has no %s days" % (city.path, split))
    episodes = [(d, s) for d in dates for s in seeds]
    rows = []
    for n in fleets:
        rows += _play_policy(policy, name, city, cfg, n, episodes, speed, low, tuned,
                             min(batch, len(episodes)), threads)
    for row in rows:
        row["speed"] = speed  # its Δ against the reference flown the same way
    args = (city, cfg, name, rows, baselines, models_dir, low_dir, tuned_dir, fleets, seeds,
            split, days)
    if out is not None:
        return _tsrl.evaluate(*args, os.fspath(out), threads)
    with tempfile.TemporaryDirectory(prefix="tsrl-evaluate-") as scratch:
        return _tsrl.evaluate(*args, os.path.join(scratch, "eval"), threads)


def random_valid_actions(obs, rng):
    """A uniformly random valid (uav, task-or-null) pair per environment: a baseline for
    benchmarks and smoke tests. `rng` is a numpy Generator."""
    mask = obs["pair_mask"]
    n = mask.shape[0]
    if n == 0:
        return np.zeros((0, 2), np.int64)
    flat = mask.reshape(n, -1)
    scores = rng.random(flat.shape) * flat
    pick = scores.argmax(axis=1)
    tasks = mask.shape[2]
    return np.stack([pick // tasks, pick % tasks - 1], axis=1).astype(np.int64)


__all__ = ["City", "Config", "DispatchEnv", "config", "evaluate", "heuristic", "load_city",
           "methods", "random_valid_actions", "UAV_COLUMNS", "TASK_COLUMNS", "GLOBAL_COLUMNS",
           "OBSERVATION_KEYS", "NULL_TASK"]

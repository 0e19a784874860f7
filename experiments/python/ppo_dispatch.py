#!/usr/bin/env python3
"""A short PPO sensing dispatcher in one file, trained against tsrl.DispatchEnv and compared
with the heuristics by tsrl.evaluate (CleanRL style: read it top to bottom). A worked example of
the Python module (docs/python.md), not a second TSRL: no cross-attention, no cloning, no
velocity controller of its own.

    PYTHONPATH=build/python python3 experiments/python/ppo_dispatch.py --city out/hangzhou \
        --minutes 5 --out out/ppo-python

The policy scores every (UAV, task) pair and every UAV's null action from the pair's features
(the UAV row, the task row, the global vector, the pair's added and straight-line distance),
masked by pair_mask, as one categorical over num_uavs x (num_tasks + 1). The reward is ΔJ plus
train-high's shaping terms (info["reward_timeout"], info["reward_shape"]), scaled by 1e-3.
"""

import argparse
import time

import numpy as np
import torch
from torch import nn

import tsrl


def parse_args():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--city", required=True, help="a city folder (tsrl preprocess)")
    p.add_argument("--out", help="write the evaluation's results.csv / summary.csv here")
    p.add_argument("--minutes", type=float, default=5.0, help="training time budget")
    p.add_argument("--updates", type=int, default=0, help="stop after this many updates (0: time)")
    p.add_argument("--num-envs", type=int, default=8)
    p.add_argument("--steps", type=int, default=32, help="decisions per environment per update")
    p.add_argument("--epochs", type=int, default=4)
    p.add_argument("--lr", type=float, default=3e-4)
    p.add_argument("--gamma", type=float, default=0.99)
    p.add_argument("--gae-lambda", type=float, default=0.95)
    p.add_argument("--clip", type=float, default=0.2)
    p.add_argument("--entropy", type=float, default=0.01)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=1, help="torch and environment threads")
    p.add_argument("--eval-days", type=int, default=0, help="test days to evaluate (0: all)")
    p.add_argument("--eval-seeds", type=int, default=2)
    return p.parse_args()


class PairPolicy(nn.Module):
    """Logits for every (UAV, task-or-null) pair, and a value from the pooled UAV rows."""

    def __init__(self, uav_dim, task_dim, global_dim, hidden=64):
        super().__init__()
        self.uav = nn.Sequential(nn.Linear(uav_dim + global_dim, hidden), nn.Tanh())
        self.task = nn.Sequential(nn.Linear(task_dim, hidden), nn.Tanh())
        self.pair = nn.Sequential(nn.Linear(2 * hidden + 2, hidden), nn.Tanh(),
                                  nn.Linear(hidden, 1))
        self.null = nn.Linear(hidden, 1)
        self.value = nn.Sequential(nn.Linear(hidden, hidden), nn.Tanh(), nn.Linear(hidden, 1))

    def forward(self, obs):
        n, u, _ = obs["uav"].shape
        t = obs["task"].shape[1]
        g = obs["global"].unsqueeze(1).expand(n, u, -1)
        hu = self.uav(torch.cat([obs["uav"], g], dim=-1))                 # n, u, h
        ht = self.task(obs["task"])                                       # n, t, h
        dist = torch.stack([obs["added_distance_m"], obs["distance_m"]], dim=-1) / 1e4
        pairs = torch.cat([hu.unsqueeze(2).expand(n, u, t, -1),
                           ht.unsqueeze(1).expand(n, u, t, -1), dist], dim=-1)
        logits = torch.cat([self.null(hu), self.pair(pairs).squeeze(-1)], dim=2)  # n, u, t+1
        logits = logits.masked_fill(~obs["pair_mask"], -1e9).reshape(n, -1)
        return logits, self.value(hu.mean(dim=1)).squeeze(-1)


def as_tensors(obs):
    return {k: torch.from_numpy(np.array(v)) for k, v in obs.items()}  # np.array: a copy


def to_actions(flat, tasks_plus_null):
    flat = flat.numpy()
    return np.stack([flat // tasks_plus_null, flat % tasks_plus_null - 1], axis=1)


def train(args, city):
    env = tsrl.DispatchEnv(city, split="train", num_envs=args.num_envs, seed=args.seed,
                           threads=args.threads)
    obs, _ = env.reset()
    policy = PairPolicy(len(tsrl.UAV_COLUMNS), len(tsrl.TASK_COLUMNS), len(tsrl.GLOBAL_COLUMNS))
    optimiser = torch.optim.Adam(policy.parameters(), lr=args.lr)
    width = env.num_tasks + 1
    deadline = time.monotonic() + args.minutes * 60
    update, days, day_profits = 0, 0, []
    while (args.updates and update < args.updates) or (not args.updates and
                                                          time.monotonic() < deadline):
        batch = {"obs": [], "action": [], "logp": [], "value": [], "reward": [], "done": []}
        for _ in range(args.steps):
            tensors = as_tensors(obs)
            with torch.no_grad():
                logits, value = policy(tensors)
                dist = torch.distributions.Categorical(logits=logits)
                action = dist.sample()
            obs, reward, terminated, _, info = env.step(to_actions(action, width))
            shaped = reward + info["reward_timeout"] + info["reward_shape"]
            batch["obs"].append(tensors)
            batch["action"].append(action)
            batch["logp"].append(dist.log_prob(action))
            batch["value"].append(value)
            batch["reward"].append(torch.as_tensor(shaped * 1e-3, dtype=torch.float32))
            batch["done"].append(torch.as_tensor(terminated, dtype=torch.float32))
            for final in info["final"]:
                days += 1
                day_profits.append(final["profit"])
        with torch.no_grad():
            _, next_value = policy(as_tensors(obs))
        advantages = gae(batch, next_value, args.gamma, args.gae_lambda)
        returns = advantages + torch.stack(batch["value"])
        ppo_update(policy, optimiser, batch, advantages, returns, args)
        update += 1
        recent = np.mean(day_profits[-10:]) if day_profits else float("nan")
        print("update %d: %d days played, mean J of the last 10: %.0f" % (update, days, recent),
              flush=True)
    return policy


def gae(batch, next_value, gamma, lam):
    rewards, dones, values = batch["reward"], batch["done"], batch["value"]
    advantages = torch.zeros(len(rewards), *next_value.shape)
    last = torch.zeros_like(next_value)
    for k in reversed(range(len(rewards))):
        following = next_value if k + 1 == len(rewards) else values[k + 1]
        live = 1.0 - dones[k]
        delta = rewards[k] + gamma * following * live - values[k]
        last = delta + gamma * lam * live * last
        advantages[k] = last
    return advantages


def ppo_update(policy, optimiser, batch, advantages, returns, args):
    obs = {k: torch.cat([o[k] for o in batch["obs"]]) for k in batch["obs"][0]}
    actions = torch.cat(batch["action"])
    old_logp = torch.cat(batch["logp"])
    adv = advantages.reshape(-1)
    adv = (adv - adv.mean()) / (adv.std() + 1e-8)
    ret = returns.reshape(-1)
    for _ in range(args.epochs):
        logits, value = policy(obs)
        dist = torch.distributions.Categorical(logits=logits)
        ratio = torch.exp(dist.log_prob(actions) - old_logp)
        clipped = torch.clamp(ratio, 1 - args.clip, 1 + args.clip)
        loss = (-torch.min(ratio * adv, clipped * adv).mean()
                + 0.5 * ((value - ret) ** 2).mean() - args.entropy * dist.entropy().mean())
        optimiser.zero_grad()
        loss.backward()
        nn.utils.clip_grad_norm_(policy.parameters(), 0.5)
        optimiser.step()


def main():
    args = parse_args()
    torch.manual_seed(args.seed)
    torch.set_num_threads(args.threads)
    city = tsrl.load_city(args.city)
    policy = train(args, city)

    def greedy(obs):
        with torch.no_grad():
            logits, _ = policy(as_tensors(obs))
        return to_actions(logits.argmax(dim=1), obs["pair_mask"].shape[2])

    rows = tsrl.evaluate(greedy, city, baselines=["Random", "SFG", "DFG"], split="test",
                         days=args.eval_days, seeds=range(args.eval_seeds), name="PPO (Python)",
                         out=args.out, threads=args.threads)
    print("%-14s %5s %12s %22s" % ("method", "UAVs", "J mean", "Δ vs best baseline [95 %]"))
    for r in rows:
        delta = ("%+.2f %% [%+.2f, %+.2f]" % (100 * r["delta_vs_best_baseline"],
                                              100 * r["delta_ci_low"], 100 * r["delta_ci_high"])
                 if r["delta_vs_best_baseline"] is not None else "best baseline")
        print("%-14s %5d %12.0f %22s" % (r["method"], r["uavs"], r["profit_mean"], delta))


if __name__ == "__main__":
    main()

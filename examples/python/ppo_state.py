"""PPO in PyTorch on the state observation: learns to drive a flat route (train-25) in minutes on
two cores. One file, nothing but offroad, numpy and torch (Debian: python3-torch).

    PYTHONPATH=build/python python3 examples/python/ppo_state.py --minutes 10 --out ppo_state.pt

Then evaluate it under the harness as any controller (examples/python/evaluate_and_table.py, or
`offroad eval --controller py:ppo_state:TorchPolicy` with OFFROAD_PPO_POLICY=ppo_state.pt and this
folder on PYTHONPATH). docs/python.md walks through it.
"""

import argparse
import os
import time

import numpy as np
import torch
from torch import nn

import offroad


class ActorCritic(nn.Module):
    """A Gaussian policy (tanh MLP mean, state-independent log std) and a value MLP, on normalised inputs."""

    def __init__(self, size, hidden=64):
        super().__init__()
        self.register_buffer("mean", torch.zeros(size))
        self.register_buffer("var", torch.ones(size))
        self.register_buffer("count", torch.tensor(1e-4))
        self.actor = nn.Sequential(nn.Linear(size, hidden), nn.Tanh(), nn.Linear(hidden, hidden), nn.Tanh(),
                                   nn.Linear(hidden, 2))
        self.critic = nn.Sequential(nn.Linear(size, hidden), nn.Tanh(), nn.Linear(hidden, hidden), nn.Tanh(),
                                    nn.Linear(hidden, 1))
        self.log_std = nn.Parameter(torch.full((2,), -0.5))
        nn.init.orthogonal_(self.actor[-1].weight, 0.01)
        nn.init.zeros_(self.actor[-1].bias)

    def update_normaliser(self, x):
        """Running mean and variance of the observations (parallel Welford update)."""
        batch_mean, batch_var, n = x.mean(0), x.var(0, unbiased=False), x.shape[0]
        delta, total = batch_mean - self.mean, self.count + n
        self.mean += delta * n / total
        self.var = (self.var * self.count + batch_var * n + delta ** 2 * self.count * n / total) / total
        self.count = total

    def normalise(self, x):
        return torch.clamp((x - self.mean) / torch.sqrt(self.var + 1e-8), -10, 10)

    def distribution(self, obs):
        z = self.normalise(obs)
        return torch.distributions.Normal(self.actor(z), self.log_std.exp()), self.critic(z).squeeze(-1)


class TorchPolicy:
    """The trained policy as an offroad controller (deterministic: the mean action), loaded from
    $OFFROAD_PPO_POLICY (default ppo_state.pt in the working directory)."""

    observation = "state"

    def __init__(self, path=None):
        torch.set_num_threads(1)
        path = path or os.environ.get("OFFROAD_PPO_POLICY", "ppo_state.pt")
        saved = torch.load(path)
        self.model = ActorCritic(saved["size"], saved["hidden"])
        self.model.load_state_dict(saved["model"])
        self.model.eval()

    def act(self, obs):
        with torch.no_grad():
            dist, _ = self.model.distribution(torch.as_tensor(obs).unsqueeze(0))
        return dist.mean[0].clamp(-1, 1).numpy()


def train(args):
    torch.manual_seed(args.seed)
    torch.set_num_threads(1)  # the envs' C++ threads use the cores
    envs = offroad.make_vec(args.suite, args.envs, route=args.route, observation="state", seed=args.seed,
                            threads=args.threads)
    size = envs.single_observation_space.shape[0]
    model = ActorCritic(size, args.hidden)
    optimiser = torch.optim.Adam(model.parameters(), lr=args.lr)
    obs, _ = envs.reset()
    obs = torch.as_tensor(obs)
    start, steps, iteration = time.time(), 0, 0
    finished = []  # (return, outcome, completion) of the episodes ended since the last report
    returns = np.zeros(args.envs)
    while time.time() - start < args.minutes * 60 and iteration < args.iterations:
        iteration += 1
        T, N = args.rollout, args.envs
        b_obs, b_act = torch.zeros(T, N, size), torch.zeros(T, N, 2)
        b_logp, b_val, b_rew = torch.zeros(T, N), torch.zeros(T, N), torch.zeros(T, N)
        b_done, b_next_val = torch.zeros(T, N), torch.zeros(T, N)
        model.update_normaliser(obs)
        for t in range(T):
            with torch.no_grad():
                dist, value = model.distribution(obs)
                action = dist.sample()
            next_obs, reward, terminated, truncated, info = envs.step(action.clamp(-1, 1).numpy())
            next_obs = torch.as_tensor(next_obs)
            b_obs[t], b_act[t], b_logp[t], b_val[t] = obs, action, dist.log_prob(action).sum(-1), value
            b_rew[t] = torch.as_tensor(reward, dtype=torch.float32)
            with torch.no_grad():
                _, next_value = model.distribution(next_obs)
            returns += reward
            for e in np.flatnonzero(terminated | truncated):
                final = info["final_info"][e]
                finished.append((returns[e], final["outcome"], final["completion"]))
                returns[e] = 0.0
                if truncated[e]:  # a time limit: bootstrap from the episode's final state
                    with torch.no_grad():
                        _, v = model.distribution(torch.as_tensor(info["final_observation"][e]).unsqueeze(0))
                    next_value[e] = v[0]
            b_next_val[t] = next_value
            b_done[t] = torch.as_tensor(terminated | truncated, dtype=torch.float32)
            # a terminal state has no value; a truncated one keeps the bootstrapped value
            b_next_val[t] *= 1.0 - torch.as_tensor(terminated, dtype=torch.float32)
            obs = next_obs
            model.update_normaliser(obs)
        steps += T * N
        # GAE(lambda): the advantage chain stops at every episode end
        advantages = torch.zeros(T, N)
        last = torch.zeros(N)
        for t in reversed(range(T)):
            delta = b_rew[t] + args.gamma * b_next_val[t] - b_val[t]
            last = delta + args.gamma * args.lam * (1.0 - b_done[t]) * last
            advantages[t] = last
        targets = advantages + b_val
        flat = lambda x: x.reshape(T * N, *x.shape[2:])  # noqa: E731
        o, a, lp, adv, ret = flat(b_obs), flat(b_act), flat(b_logp), flat(advantages), flat(targets)
        for _ in range(args.epochs):
            for idx in torch.randperm(T * N).split(args.minibatch):
                dist, value = model.distribution(o[idx])
                ratio = (dist.log_prob(a[idx]).sum(-1) - lp[idx]).exp()
                norm_adv = (adv[idx] - adv[idx].mean()) / (adv[idx].std() + 1e-8)
                policy_loss = -torch.min(ratio * norm_adv, ratio.clamp(1 - args.clip, 1 + args.clip) * norm_adv).mean()
                loss = policy_loss + 0.5 * (value - ret[idx]).pow(2).mean() - 0.001 * dist.entropy().sum(-1).mean()
                optimiser.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(model.parameters(), 0.5)
                optimiser.step()
        if finished:
            success = np.mean([f[1] == "success" for f in finished])
            print(f"iter {iteration:4d}  {steps:7d} steps  {time.time() - start:6.0f} s  episodes {len(finished):3d}  "
                  f"return {np.mean([f[0] for f in finished]):7.2f}  completion {np.mean([f[2] for f in finished]):.2f}  "
                  f"success {success:.2f}", flush=True)
            finished = []
    torch.save({"model": model.state_dict(), "size": size, "hidden": args.hidden}, args.out)
    print(f"wrote {args.out} after {steps} steps in {time.time() - start:.0f} s")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--suite", default="train")
    p.add_argument("--route", default="train-25", help="a flat route of the train suite")
    p.add_argument("--envs", type=int, default=8)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--rollout", type=int, default=128, help="steps per env per iteration")
    p.add_argument("--iterations", type=int, default=10 ** 9)
    p.add_argument("--minutes", type=float, default=10.0, help="wall-clock budget")
    p.add_argument("--hidden", type=int, default=64)
    p.add_argument("--lr", type=float, default=3e-4)
    p.add_argument("--gamma", type=float, default=0.99)
    p.add_argument("--lam", type=float, default=0.95)
    p.add_argument("--clip", type=float, default=0.2)
    p.add_argument("--epochs", type=int, default=5)
    p.add_argument("--minibatch", type=int, default=256)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="ppo_state.pt")
    train(p.parse_args())


if __name__ == "__main__":
    main()

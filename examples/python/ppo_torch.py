#!/usr/bin/env python3
"""A compact PPO in PyTorch on navsafe's in-process vector env.

    PYTHONPATH=build/python /usr/bin/python3 examples/python/ppo_torch.py \
        --total-steps 3000000 --out runs/ppo_torch

One file, no framework: an MLP actor-critic over the flat observation
(docs/observation.md) with running observation normalisation, a Gaussian
policy whose sample is clipped to [-1, 1] and mapped onto the action box
(as navsafe's C++ agent does), GAE, the clipped surrogate, and timeouts
bootstrapped from the final observation (same-step autoreset:
``infos["final_obs"]``). At the end (and every --eval-every updates) the
deterministic policy is judged by ``navsafe.evaluate`` on SPEC §8's
benchmark set, as navsafe-bench-policy judges the C++ agent's checkpoints.

Defaults follow what worked on this project's 2-core machine (docs/python.md):
64 envs x 128 steps per update, 4 epochs, minibatch 2048, gamma 0.99, lambda
0.95, clip 0.2, lr 3e-4 annealed linearly, entropy 0.005, initial log-std
-0.5, one torch thread.
"""

import argparse
import json
import os
import time

import numpy as np
import torch
from torch import nn

import navsafe


class RunningNorm:
    """Per-feature running mean and variance (parallel Welford), clipped."""

    def __init__(self, dim, clip=10.0):
        self.mean = np.zeros(dim, np.float64)
        self.var = np.ones(dim, np.float64)
        self.count = 1e-4
        self.clip = clip

    def update(self, x):
        x = x.reshape(-1, x.shape[-1]).astype(np.float64)
        n, m, v = len(x), x.mean(0), x.var(0)
        total = self.count + n
        delta = m - self.mean
        self.mean = self.mean + delta * n / total
        self.var = (self.var * self.count + v * n + delta**2 * self.count * n / total) / total
        self.count = total

    def __call__(self, x):
        z = (x - self.mean) / np.sqrt(self.var + 1e-8)
        return np.clip(z, -self.clip, self.clip).astype(np.float32)


class ActorCritic(nn.Module):
    def __init__(self, obs_dim, hidden=(256, 128, 64), log_std=-0.5):
        super().__init__()
        layers, d = [], obs_dim
        for h in hidden:
            layers += [nn.Linear(d, h), nn.Tanh()]
            d = h
        self.trunk = nn.Sequential(*layers)
        self.mu = nn.Linear(d, 2)
        self.value = nn.Linear(d, 1)
        self.log_std = nn.Parameter(torch.full((2,), float(log_std)))
        nn.init.orthogonal_(self.mu.weight, 0.01)
        nn.init.zeros_(self.mu.bias)

    def forward(self, x):
        h = self.trunk(x)
        return self.mu(h), self.log_std.expand(len(x), 2), self.value(h).squeeze(-1)


def to_box(u, low, high):
    """clip(u, -1, 1) mapped affinely onto the action box."""
    return low + (np.clip(u, -1.0, 1.0) + 1.0) * 0.5 * (high - low)


def evaluate(net, norm, low, high, episodes, seed, out_dir=None, profile="table1", variant="dz"):
    """The deterministic policy (clipped mean) judged by navsafe's evaluator."""

    def policy(obs):
        with torch.no_grad():
            mu, _, _ = net(torch.from_numpy(norm(obs)))
        return to_box(mu.numpy().astype(np.float64), low, high)

    return navsafe.evaluate(policy, set="paper", episodes=episodes, seed=seed, out_dir=out_dir,
                            profile=profile, variant=variant, label="ppo_torch")


def train(
    total_steps=3_000_000,
    num_envs=64,
    rollout=128,
    epochs=4,
    minibatch=2048,
    lr=3e-4,
    gamma=0.99,
    lam=0.95,
    clip=0.2,
    ent_coef=0.005,
    vf_coef=0.5,
    max_grad_norm=0.5,
    seed=1,
    profile="table1",
    variant="dz",
    num_humans=None,
    updates=None,
    eval_every=0,
    eval_episodes=100,
    out=None,
    log=print,
):
    """Trains and returns the per-update statistics (a list of dicts)."""
    torch.manual_seed(seed)
    torch.set_num_threads(1)
    env = navsafe.make_vec(profile=profile, variant=variant, num_envs=num_envs, seed=seed,
                           num_humans=num_humans)
    n, d = env.num_envs, env.obs_dim
    low = env.single_action_space.low.astype(np.float64)
    high = env.single_action_space.high.astype(np.float64)
    net = ActorCritic(d)
    opt = torch.optim.Adam(net.parameters(), lr=lr, eps=1e-5)
    norm = RunningNorm(d)
    rng = np.random.default_rng(seed)
    num_updates = updates if updates is not None else max(1, total_steps // (n * rollout))

    obs_buf = np.zeros((rollout, n, d), np.float32)  # raw observations
    u_buf = np.zeros((rollout, n, 2), np.float32)
    logp_buf = np.zeros((rollout, n), np.float32)
    val_buf = np.zeros((rollout, n), np.float32)
    rew_buf = np.zeros((rollout, n), np.float32)
    done_buf = np.zeros((rollout, n), np.float32)

    obs, _ = env.reset(seed=seed)
    obs = obs.copy()  # the env's views are overwritten by the next step
    norm.update(obs)
    stats, steps, t0 = [], 0, time.time()
    for update in range(1, num_updates + 1):
        frac = 1.0 - (update - 1) / num_updates
        for g in opt.param_groups:
            g["lr"] = lr * frac
        outcomes, returns = [], []
        # Rollout: the policy samples, the env steps all envs in one call.
        for t in range(rollout):
            x = torch.from_numpy(norm(obs))
            with torch.no_grad():
                mu, log_std, v = net(x)
            std = log_std.detach().exp().numpy()
            u = mu.numpy() + std * rng.standard_normal((n, 2)).astype(np.float32)
            logp = -0.5 * (((u - mu.numpy()) / std) ** 2 + 2 * np.log(std) + np.log(2 * np.pi))
            obs_buf[t] = obs
            u_buf[t] = u
            logp_buf[t] = logp.sum(1)
            val_buf[t] = v.numpy()
            nobs, r, term, trunc, info = env.step(to_box(u.astype(np.float64), low, high))
            r = r.astype(np.float32)
            if trunc.any():  # a timeout is not an end: bootstrap from the final obs
                with torch.no_grad():
                    _, _, fv = net(torch.from_numpy(norm(info["final_obs"][trunc])))
                r[trunc] += gamma * fv.numpy()
            rew_buf[t] = r
            done_buf[t] = term | trunc
            ended = info["_episode"]
            outcomes += list(info["outcome"][ended])
            returns += list(info["episode"]["r"][ended])
            obs = nobs.copy()
        steps += n * rollout
        norm_obs = norm(obs_buf)
        with torch.no_grad():
            _, _, last_v = net(torch.from_numpy(norm(obs)))
        # GAE(lambda) over the rollout.
        adv = np.zeros_like(rew_buf)
        next_v, gae = last_v.numpy(), np.zeros(n, np.float32)
        for t in reversed(range(rollout)):
            nonterminal = 1.0 - done_buf[t]
            delta = rew_buf[t] + gamma * next_v * nonterminal - val_buf[t]
            gae = delta + gamma * lam * nonterminal * gae
            adv[t] = gae
            next_v = val_buf[t]
        ret = adv + val_buf
        norm.update(obs_buf)  # statistics for the next rollout (frozen within one)

        # PPO epochs over shuffled minibatches.
        B = rollout * n
        X = torch.from_numpy(norm_obs.reshape(B, d))
        U = torch.from_numpy(u_buf.reshape(B, 2))
        LP = torch.from_numpy(logp_buf.reshape(B))
        A = torch.from_numpy(adv.reshape(B))
        R = torch.from_numpy(ret.reshape(B))
        mb = min(minibatch, B)
        for _ in range(epochs):
            perm = torch.from_numpy(rng.permutation(B))
            for k in range(0, B - mb + 1, mb):
                idx = perm[k : k + mb]
                mu, log_std, v = net(X[idx])
                dist = torch.distributions.Normal(mu, log_std.exp())
                logp = dist.log_prob(U[idx]).sum(1)
                a = A[idx]
                a = (a - a.mean()) / (a.std() + 1e-8)
                ratio = (logp - LP[idx]).exp()
                pg = -torch.min(ratio * a, ratio.clamp(1 - clip, 1 + clip) * a).mean()
                vf = 0.5 * ((v - R[idx]) ** 2).mean()
                ent = dist.entropy().sum(1).mean()
                loss = pg + vf_coef * vf - ent_coef * ent
                opt.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(net.parameters(), max_grad_norm)
                opt.step()

        outcomes = np.array(outcomes, dtype=np.int32)
        s = {
            "update": update,
            "env_steps": steps,
            "wall_s": round(time.time() - t0, 2),
            "mean_step_reward": float(rew_buf.mean()),
            "episodes": int(len(outcomes)),
            "mean_return": float(np.mean(returns)) if returns else float("nan"),
            "success": float(np.mean(outcomes == 1)) if len(outcomes) else float("nan"),
            "collision": float(np.mean(outcomes == 2)) if len(outcomes) else float("nan"),
            "timeout": float(np.mean(outcomes == 3)) if len(outcomes) else float("nan"),
        }
        if eval_every and (update % eval_every == 0 or update == num_updates):
            res = evaluate(net, norm, low, high, eval_episodes, seed=1, profile=profile,
                           variant=variant,
                           out_dir=os.path.join(out, f"eval_{update}") if out else None)
            s["eval_success"] = res["success_rate"]["value"]
            s["eval_collision"] = res["collision_rate"]["value"]
        stats.append(s)
        log(json.dumps(s))
    if out:
        os.makedirs(out, exist_ok=True)
        torch.save({"net": net.state_dict(), "obs_mean": norm.mean, "obs_var": norm.var},
                   os.path.join(out, "ppo_torch.pt"))
    return stats, (net, norm, low, high)


def main():
    p = argparse.ArgumentParser(description="Compact PPO (PyTorch) on navsafe's vector env")
    p.add_argument("--total-steps", type=int, default=3_000_000)
    p.add_argument("--num-envs", type=int, default=64)
    p.add_argument("--rollout", type=int, default=128)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--profile", default="table1")
    p.add_argument("--variant", default="dz", choices=["raw", "sz", "dz"])
    p.add_argument("--num-humans", type=int, default=None)
    p.add_argument("--eval-every", type=int, default=50, help="updates between evaluations")
    p.add_argument("--eval-episodes", type=int, default=100)
    p.add_argument("--final-eval-episodes", type=int, default=500)
    p.add_argument("--out", default=None, help="directory for the model, logs and evaluations")
    a = p.parse_args()
    logf = None
    if a.out:
        os.makedirs(a.out, exist_ok=True)
        logf = open(os.path.join(a.out, "train_log.jsonl"), "w")

    def log(line):
        print(line, flush=True)
        if logf:
            logf.write(line + "\n")
            logf.flush()

    stats, (net, norm, low, high) = train(
        total_steps=a.total_steps, num_envs=a.num_envs, rollout=a.rollout, seed=a.seed,
        profile=a.profile, variant=a.variant, num_humans=a.num_humans, eval_every=a.eval_every,
        eval_episodes=a.eval_episodes, out=a.out, log=log)
    t = time.time()
    res = evaluate(net, norm, low, high, a.final_eval_episodes, seed=1, profile=a.profile,
                   variant=a.variant, out_dir=os.path.join(a.out, "final") if a.out else None)
    print(res["table1_md"])
    log(json.dumps({"final_eval_episodes": a.final_eval_episodes,
                    "success": res["success_rate"]["value"],
                    "collision": res["collision_rate"]["value"],
                    "timeout": res["timeout_rate"]["value"],
                    "train_wall_s": stats[-1]["wall_s"], "eval_wall_s": round(time.time() - t, 1)}))


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Trains a policy on a reward CR-IRL recovered, locally, through
crirl.wrappers.RewardWrapper (numpy only; no server, no gymnasium needed):

    build/client/crirl lqg generate --dim 1 --episodes 20 --out /tmp/lqg
    build/client/crirl solve --trajectories /tmp/lqg/trajectories.csv --sigma 1 \\
        --penalize --model /tmp/lqg/model.json
    PYTHONPATH=build/client/python python3 client/examples/train_on_learned_reward.py \\
        /tmp/lqg/model.json /tmp/lqg/expert.json

The environment is the 1-D LQG of the expert file (s' = A s + B a + noise,
true reward -(Q s^2 + R a^2), the spec `crirl lqg generate` writes), with
gymnasium's reset/step API. The learner is a linear Gaussian policy
a ~ N(k s, sigma^2) trained by G(PO)MDP with a constant baseline per step
and Adam (thesis 5.3: the learner only ever sees the learned reward); the
true reward the wrapper keeps in info["true_reward"] is only reported.
Prints one line per 10 iterations and finally "final k K error E" with
E = |k - k*| (k* the expert's optimal gain).
"""
import argparse
import json

import numpy as np

from crirl import RewardModel
from crirl.wrappers import RewardWrapper, reward_fn


class Lqg1d:
    """1-D LQG with gymnasium's API: reset(seed=None, options=None) -> (obs,
    info), step(a) -> (obs, reward, terminated, truncated, info)."""

    def __init__(self, spec, horizon=None):
        self.a, self.b = spec["A"][0][0], spec["B"][0][0]
        self.q, self.r = spec["Q"][0][0], spec["R"][0][0]
        self.noise = spec["noise_std"]
        self.s0 = spec["s0"][0]
        self.state_clip, self.action_clip = spec["state_clip"], spec["action_clip"]
        self.horizon = horizon or spec["horizon"]
        self.rng = np.random.default_rng()
        self.s, self.t = 0.0, 0

    def reset(self, seed=None, options=None):
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        self.s, self.t = self.s0, 0
        return np.array([self.s]), {}

    def step(self, action):
        u = float(np.clip(np.asarray(action).ravel()[0], -self.action_clip, self.action_clip))
        reward = -(self.q * self.s ** 2 + self.r * u ** 2)
        self.s = float(np.clip(self.a * self.s + self.b * u + self.noise * self.rng.normal(),
                               -self.state_clip, self.state_clip))
        self.t += 1
        return np.array([self.s]), reward, False, self.t >= self.horizon, {}


def train(model_path, expert_path, iterations=40, episodes=10, horizon=None, k0=-0.2, sigma=1.0,
          learning_rate=0.02, seed=1, log=print):
    """Runs the learner; returns (k, |k - k*|, per-iteration learned and true returns)."""
    expert = json.load(open(expert_path))
    k_star = expert["K"][0][0]
    model = RewardModel.load(model_path)
    env = RewardWrapper(Lqg1d(expert["spec"], horizon), model)
    horizon = env.horizon  # the spec's (100) unless given; read through the wrapper
    batch_reward = reward_fn(model)
    rng = np.random.default_rng(seed)
    k, m, v = k0, 0.0, 0.0
    history = []
    for it in range(iterations):
        grads = np.zeros((episodes, horizon))
        rewards = np.zeros((episodes, horizon))
        true_return = 0.0
        for e in range(episodes):
            obs, _ = env.reset(seed=int(rng.integers(2 ** 31)))
            states, actions = [], []
            for t in range(horizon):
                s = float(obs[0])
                a = k * s + sigma * rng.normal()
                obs, r, terminated, truncated, info = env.step(np.array([a]))
                grads[e, t] = (a - k * s) * s / sigma ** 2      # d/dk log N(a; k s, sigma^2)
                rewards[e, t] = r
                true_return += info["true_reward"]
                states.append(s)
                actions.append(a)
                if terminated or truncated:
                    break
            # The batched form gives the same rewards (imitation's shape).
            assert np.allclose(batch_reward(np.array(states)[:, None], np.array(actions)[:, None], None, None),
                               rewards[e, :len(states)])
        # G(PO)MDP: each reward weighted by the scores up to its step, minus a per-step baseline.
        cum = np.cumsum(grads, axis=1)
        baseline = (cum ** 2 * rewards).mean(0) / np.maximum((cum ** 2).mean(0), 1e-12)
        g = float(((rewards - baseline) * cum).sum(1).mean())
        m = 0.9 * m + 0.1 * g                                    # Adam
        v = 0.999 * v + 0.001 * g * g
        k += learning_rate * (m / (1 - 0.9 ** (it + 1))) / (np.sqrt(v / (1 - 0.999 ** (it + 1))) + 1e-8)
        history.append((rewards.sum(1).mean(), true_return / episodes))
        if log and (it % 10 == 0 or it == iterations - 1):
            log(f"iteration {it:3d}  k {k:+.4f}  learned return {history[-1][0]:9.3f}  "
                f"true return {history[-1][1]:9.2f}")
    return k, abs(k - k_star), history


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("model", help="crirl solve --model JSON (or --out result JSON)")
    p.add_argument("expert", help="expert.json of crirl lqg generate (the environment and k*)")
    p.add_argument("--iterations", type=int, default=40)
    p.add_argument("--seed", type=int, default=1)
    a = p.parse_args()
    k, error, _ = train(a.model, a.expert, iterations=a.iterations, seed=a.seed)
    print(f"final k {k:.4f} error {error:.4f}")


if __name__ == "__main__":
    main()

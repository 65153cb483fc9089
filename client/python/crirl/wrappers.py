"""A learned reward inside reinforcement-learning loops.

RewardWrapper(env, model) wraps any environment with gymnasium's API
(reset(seed=None, options=None) -> (obs, info); step(action) -> (obs, reward,
terminated, truncated, info)): step returns model(obs, action), the learned
reward of the pair the action was taken in, and keeps the environment's own
reward in info["true_reward"]. It subclasses gymnasium.Wrapper when gymnasium
is importable (it is not in Debian; nothing here needs it) and is a plain
object with the same attributes otherwise.

reward_fn(model) gives the batched form imitation's reward wrappers and
vector environments call: fn(obs, acts, next_obs, dones) -> rewards (n,).

The reward is R(s, a) of the state the action was taken in (CR-IRL recovers
a state-action reward, thesis 3.1): the wrapper remembers the last
observation, reset sets it.
"""
from __future__ import annotations

from typing import Any, Callable, Optional

import numpy as np

try:  # gymnasium is optional (not packaged by Debian)
    import gymnasium as _gym
    _Base = _gym.Wrapper
except ImportError:  # pragma: no cover - depends on the environment
    _gym = None
    _Base = object

HAVE_GYMNASIUM = _gym is not None


def _as_state_batch(obs, model) -> np.ndarray:
    """One observation or a batch as the model's state array."""
    x = np.asarray(obs)
    if model.kind == "finite":
        return x.reshape(-1).astype(np.int64)
    return np.asarray(x, dtype=np.float64).reshape(-1, model.state_dim)


def _as_action_batch(act, model, n: int) -> np.ndarray:
    x = np.asarray(act)
    if model.kind == "finite":
        return x.reshape(-1).astype(np.int64)
    return np.asarray(x, dtype=np.float64).reshape(n, model.action_dim)


class RewardWrapper(_Base):
    """env with its reward replaced by model(obs, action).

    step(a) returns (obs', R(obs, a), terminated, truncated, info) with
    info["true_reward"] the environment's reward; reset(...) is passed
    through. `model` is any crirl.RewardModel (or a callable
    (states, actions) -> rewards on batches of one); `scale` multiplies the
    learned reward. Attribute access falls through to env."""

    def __init__(self, env, model: Callable, scale: float = 1.0):
        if HAVE_GYMNASIUM:
            super().__init__(env)
        self.env = env
        self.model = model
        self.scale = float(scale)
        self._obs: Optional[Any] = None

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        """env.reset(seed=seed, options=options); remembers the observation."""
        obs, info = self.env.reset(seed=seed, options=options)
        self._obs = obs
        return obs, info

    def step(self, action):
        """One env step with the learned reward of (previous obs, action)."""
        if self._obs is None:
            raise RuntimeError("step before reset: call reset() first")
        obs, true_reward, terminated, truncated, info = self.env.step(action)
        s = _as_state_batch(self._obs, self.model)
        reward = float(self.model(s, _as_action_batch(action, self.model, len(s)))[0]) * self.scale
        info = dict(info)
        info["true_reward"] = true_reward
        self._obs = obs
        return obs, reward, terminated, truncated, info

    def __getattr__(self, name):
        # Only reached when normal lookup fails (the plain-object case, or
        # gymnasium attributes it does not forward).
        if name in ("env", "model", "scale", "_obs"):
            raise AttributeError(name)
        return getattr(self.env, name)


def reward_fn(model: Callable, scale: float = 1.0) -> Callable:
    """The batched reward in imitation's shape:
    fn(obs (n, ...), acts (n, ...), next_obs, dones) -> float64 (n,), the
    learned R(obs_i, acts_i) (next_obs and dones are not used: CR-IRL's
    reward is a function of the state-action pair)."""
    def fn(obs, acts, next_obs=None, dones=None) -> np.ndarray:
        s = _as_state_batch(obs, model)
        return np.asarray(model(s, _as_action_batch(acts, model, len(s))), dtype=np.float64) * scale
    return fn


__all__ = ["HAVE_GYMNASIUM", "RewardWrapper", "reward_fn"]

"""crirl.wrappers on an environment with gymnasium's API (gymnasium itself
is not in Debian): step returns the learned R(s, a) of the state the action
was taken in and keeps the true reward in info["true_reward"]; reward_fn
is the same reward in imitation's batched shape; the example
client/examples/train_on_learned_reward.py moves a policy towards the
expert's gain on the learned reward alone."""
import importlib.util
import json
import os

import numpy as np
import pytest

import crirl
from crirl.wrappers import HAVE_GYMNASIUM, RewardWrapper, reward_fn
from conftest import SOURCE_DIR


class Chain:
    """States 0..4, action 1 moves right, 0 left; true reward = state."""

    def __init__(self):
        self.s = 0
        self.horizon = 7

    def reset(self, seed=None, options=None):
        self.s = (options or {}).get("start", 0)
        return self.s, {"seed": seed}

    def step(self, a):
        self.s = min(4, self.s + 1) if a == 1 else max(0, self.s - 1)
        return self.s, float(self.s), self.s == 4, False, {"here": self.s}


def table_model():
    return crirl.TableRewardModel(np.arange(10.0).reshape(5, 2) * 10)  # R(s, a) = 20 s + 10 a


def test_step_returns_the_learned_reward_of_the_pair_and_keeps_the_true_one():
    env = RewardWrapper(Chain(), table_model())
    obs, info = env.reset(seed=3, options={"start": 2})
    assert obs == 2 and info == {"seed": 3}
    obs, r, terminated, truncated, info = env.step(1)
    assert (obs, r, terminated, truncated) == (3, 50.0, False, False)  # R(2, 1)
    assert info == {"here": 3, "true_reward": 3.0}
    obs, r, terminated, _, info = env.step(1)
    assert (obs, r, terminated, info["true_reward"]) == (4, 70.0, True, 4.0)  # R(3, 1)
    assert env.horizon == 7  # attributes fall through to the environment
    assert HAVE_GYMNASIUM or type(env).__mro__[1] is object


def test_step_before_reset_is_refused():
    with pytest.raises(RuntimeError, match="reset"):
        RewardWrapper(Chain(), table_model()).step(1)


def test_reward_fn_is_the_batched_model():
    fn = reward_fn(table_model(), scale=0.5)
    r = fn(np.array([0, 1, 4]), np.array([1, 0, 1]), np.array([1, 0, 4]), np.array([False, False, True]))
    np.testing.assert_array_equal(r, [5.0, 10.0, 45.0])
    knn = crirl.KnnRewardModel(np.array([[0.0], [1.0]]), np.array([[0.0], [1.0]]), np.array([1.0, 2.0]),
                               crirl.KnnOptions(num_neighbors=1))
    np.testing.assert_array_equal(reward_fn(knn)(np.array([[0.1], [0.9]]), np.array([[0.0], [1.0]]), None, None),
                                  [1.0, 2.0])


def test_example_trains_towards_the_expert_gain_on_the_learned_reward(tmp_path, cli, lqg):
    cli("solve", "--trajectories", lqg / "trajectories.csv", "--sigma", 1, "--penalize",
        "--model", tmp_path / "model.json")
    path = os.path.join(SOURCE_DIR, "client", "examples", "train_on_learned_reward.py")
    spec = importlib.util.spec_from_file_location("train_on_learned_reward", path)
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    k_star = json.load(open(lqg / "expert.json"))["K"][0][0]
    k, error, history = example.train(str(tmp_path / "model.json"), str(lqg / "expert.json"), iterations=30,
                                      log=None)
    assert abs(-0.2 - k_star) > 0.4  # where it starts
    assert error == pytest.approx(abs(k - k_star)) and error < 0.3, (k, k_star)
    # The learner saw only the learned reward, in [0, 1] per step with the penalty.
    assert all(0 <= learned <= 100 for learned, _ in history)


def test_subclasses_gymnasium_wrapper_when_importable(tmp_path):
    """gymnasium is not in Debian: a stand-in module with gymnasium's Wrapper
    contract (__init__(env) keeps env) shows the class switches base."""
    import subprocess
    import sys
    (tmp_path / "gymnasium").mkdir()
    (tmp_path / "gymnasium" / "__init__.py").write_text(
        "class Wrapper:\n"
        "    def __init__(self, env):\n"
        "        self.env = env\n"
        "        self.wrapped_by_gymnasium = True\n")
    code = (
        "import gymnasium, numpy as np, crirl\n"
        "from crirl.wrappers import RewardWrapper, HAVE_GYMNASIUM\n"
        "class Env:\n"
        "    def reset(self, seed=None, options=None): return 0, {}\n"
        "    def step(self, a): return 1, -1.0, False, False, {}\n"
        "w = RewardWrapper(Env(), crirl.TableRewardModel(np.array([[3.0, 4.0], [5.0, 6.0]])))\n"
        "assert HAVE_GYMNASIUM and isinstance(w, gymnasium.Wrapper) and w.wrapped_by_gymnasium\n"
        "w.reset()\n"
        "print(w.step(1))\n")
    env = dict(os.environ)
    env["PYTHONPATH"] = f"{tmp_path}{os.pathsep}{env.get('PYTHONPATH', '')}"
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == "(1, 4.0, False, False, {'true_reward': -1.0})"

"""crirl.RewardModel against the crirl CLI on the CLI's own files: the
continuous kNN model (plain, penalised with one shared tree, penalised with
a separate penalty tree) equals `crirl reward eval --model` to 1e-9
relative; the finite table equals `crirl solve --table`; malformed model
files are refused naming the JSON path, as the C++ reader does."""
import csv
import json

import numpy as np
import pytest

import crirl
from crirl import FormatError, RewardModel


def read_reward_csv(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return np.array([float(r["reward"]) for r in rows])


def write_points(path, states, actions):
    ds, da = states.shape[1], actions.shape[1]
    with open(path, "w") as f:
        f.write(",".join([f"state_{i}" for i in range(ds)] + [f"action_{i}" for i in range(da)]) + "\n")
        for s, a in zip(states, actions):
            f.write(",".join(repr(float(x)) for x in [*s, *a]) + "\n")


def query_points(model, n, seed):
    """Points near the support (jittered support pairs) and far from it."""
    rng = np.random.default_rng(seed)
    i = rng.integers(0, model.num_support, n)
    s = model.support_states[i] + 0.05 * rng.normal(size=(n, model.state_dim))
    a = model.support_actions[i] + 0.05 * rng.normal(size=(n, model.action_dim))
    lo, hi = model.support_states.min(0) - 3, model.support_states.max(0) + 3
    s[: n // 4] = rng.uniform(lo, hi, size=(n // 4, model.state_dim))
    return s, a


SOLVE_VARIANTS = {
    "plain": [],
    "k5": ["--neighbors", 5, "--state-bandwidth", 0.3, "--action-bandwidth", 0.3],
    "penalized-shared": ["--penalize", "--alpha", 0.3, "--penalty-neighbors", 4, "--penalty-bandwidth", 0.5,
                         "--state-bandwidth", 0.7, "--action-bandwidth", 0.7],
    "penalized-separate": ["--penalize", "--state-bandwidth", 0.5, "--action-bandwidth", 2.0,
                           "--penalty-bandwidth", 0.8],
}


@pytest.mark.parametrize("variant", sorted(SOLVE_VARIANTS))
def test_knn_model_equals_cli_reward_eval(tmp_path, cli, lqg, variant):
    model_path, result_path = tmp_path / "model.json", tmp_path / "result.json"
    cli("solve", "--trajectories", lqg / "trajectories.csv", "--sigma", 1, "--model", model_path,
        "--out", result_path, *SOLVE_VARIANTS[variant])
    model = RewardModel.load(str(model_path))
    assert isinstance(model, crirl.KnnRewardModel) and model.kind == "continuous"
    assert model.options.penalize == ("--penalize" in SOLVE_VARIANTS[variant])
    s, a = query_points(model, 400, seed=1)
    write_points(tmp_path / "points.csv", s, a)
    cli("reward", "eval", "--model", model_path, "--points", tmp_path / "points.csv", "--out", tmp_path / "r.csv")
    expected = read_reward_csv(tmp_path / "r.csv")
    got = model(s, a)
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=0)
    # The continuous result document holds the same model.
    np.testing.assert_allclose(RewardModel.load(str(result_path))(s, a), expected, rtol=1e-9, atol=0)
    # 1-D arrays are columns when the dimension is 1.
    np.testing.assert_allclose(model(s[:, 0], a[:, 0]), expected, rtol=1e-9, atol=0)


def test_knn_model_at_support_with_one_neighbour_is_the_value(tmp_path, cli, lqg):
    cli("solve", "--trajectories", lqg / "trajectories.csv", "--sigma", 1, "--neighbors", 1,
        "--model", tmp_path / "m.json")
    model = RewardModel.load(str(tmp_path / "m.json"))
    np.testing.assert_array_equal(model(model.support_states, model.support_actions), model.values)


def test_finite_table_equals_cli_table(tmp_path, cli, taxi):
    cli("solve", "--trajectories", taxi / "trajectories.csv", "--features", taxi / "features.csv",
        "--num-states", 501, "--num-actions", 6, "--absorbing-state", 500, "--eps", 0.1,
        "--out", tmp_path / "r.json", "--table", tmp_path / "table.csv")
    model = RewardModel.load(str(tmp_path / "r.json"))
    assert isinstance(model, crirl.TableRewardModel) and model.table.shape == (501, 6)
    table = np.loadtxt(tmp_path / "table.csv", delimiter=",", skiprows=1)[:, 1:]
    s = np.repeat(np.arange(501), 6)
    a = np.tile(np.arange(6), 501)
    np.testing.assert_array_equal(model(s, a), table.ravel())
    with pytest.raises(ValueError, match=r"states: id 501 is outside \[0, 501\)"):
        model(np.array([501]), np.array([0]))
    with pytest.raises(ValueError, match=r"actions: id -1 is outside \[0, 6\)"):
        model(np.array([0]), np.array([-1]))


def test_query_errors_name_the_argument(tmp_path, cli, lqg):
    cli("solve", "--trajectories", lqg / "trajectories.csv", "--sigma", 1, "--model", tmp_path / "m.json")
    model = RewardModel.load(str(tmp_path / "m.json"))
    with pytest.raises(ValueError, match="states: contains NaN or infinite values"):
        model(np.array([[np.nan]]), np.array([[0.0]]))
    with pytest.raises(ValueError, match="actions: 2 columns, expected action_dim = 1"):
        model(np.zeros((3, 1)), np.zeros((3, 2)))
    with pytest.raises(ValueError, match=r"actions: 2 rows, expected 3 \(one per state\)"):
        model(np.zeros((3, 1)), np.zeros((2, 1)))
    assert model(np.zeros((0, 1)), np.zeros((0, 1))).shape == (0,)


@pytest.mark.parametrize("edit, message", [
    (lambda d: d["kernel"].update(state_bandwidth=0), "model.kernel.state_bandwidth: must be > 0, got 0"),
    (lambda d: d.pop("values"), "model.values: missing"),
    (lambda d: d["support_states"][3].append(1.0), "model.support_states[3]: 2 values, expected state_dim = 1"),
    (lambda d: d["penalty"].update(alpha=1.5), "model.penalty.alpha: must be in [0, 1], got 1.5"),
    (lambda d: d["penalty"].update(enabled=1), "model.penalty.enabled: expected true or false, got an integer"),
    (lambda d: d["kernel"].update(num_neighbors=0), "model.kernel.num_neighbors: must be >= 1, got 0"),
    (lambda d: d.update(format="x"), 'format: expected "crirl.knn_reward_model.v1"'),
])
def test_bad_model_files_are_refused_like_the_cli(tmp_path, cli, lqg, edit, message):
    cli("solve", "--trajectories", lqg / "trajectories.csv", "--sigma", 1, "--model", tmp_path / "m.json")
    doc = json.loads((tmp_path / "m.json").read_text())
    edit(doc)
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    with pytest.raises(FormatError) as e:
        RewardModel.load(str(bad))
    assert message in str(e.value) and str(e.value).startswith(str(bad) + ": ")
    write_points(tmp_path / "p.csv", np.zeros((1, 1)), np.zeros((1, 1)))
    p = cli("reward", "eval", "--model", bad, "--points", tmp_path / "p.csv", check=False)
    assert p.returncode != 0 and message in p.stderr, p.stderr


def test_throughput_of_a_1e4_point_1d_model():
    """Measured, not asserted (no wall-clock limits in tests): printed with -s."""
    import time
    rng = np.random.default_rng(0)
    s = rng.uniform(-2, 2, (10000, 1))
    a = -0.6 * s + 0.1 * rng.normal(size=s.shape)
    model = crirl.KnnRewardModel(s, a, -(s ** 2 + a ** 2).ravel())
    qi = rng.integers(0, 10000, 10 ** 6)
    qs, qa = s[qi] + 0.05 * rng.normal(size=(10 ** 6, 1)), a[qi] + 0.05 * rng.normal(size=(10 ** 6, 1))
    wall, cpu = time.perf_counter(), time.process_time()
    r = model(qs, qa)
    print(f"\n1e6 queries on a 1e4-point 1D model: {1e6 / (time.process_time() - cpu):.3g} queries per CPU "
          f"second, {1e6 / (time.perf_counter() - wall):.3g} per wall second")
    assert r.shape == (10 ** 6,) and np.all(np.isfinite(r))

"""crirl.Client on a real crirl_server: exceptions by gRPC code family,
dataclasses with string states, validated choices, watch() without a
deadline, raise_on_failure, Client.run, Result.reward_model() against the
server's EvaluateReward, and the same dataset id from `crirl upload` and
from Python."""
import numpy as np
import pytest

import crirl
from crirl import errors, formats


def test_not_found_is_a_lookup_error(client):
    with pytest.raises(LookupError) as e:
        client.job("job-does-not-exist")
    assert isinstance(e.value, errors.NotFound) and isinstance(e.value, crirl.errors.CrirlError)
    assert e.value.code().name == "NOT_FOUND" and "job-does-not-exist" in e.value.details()
    with pytest.raises(errors.NotFound):
        client.dataset("sha256:" + "0" * 64)


def test_invalid_argument_is_a_value_error_naming_the_field(client):
    with pytest.raises(ValueError) as e:
        client.upload_arrays(np.array([0, 1, 2]), np.array([1, 1, 0]), num_states=3, num_actions=2, gamma=1.5)
    assert isinstance(e.value, errors.InvalidArgument) and "gamma" in e.value.details()


def test_error_classes_cover_the_code_families():
    import grpc
    table = {"INVALID_ARGUMENT": ValueError, "OUT_OF_RANGE": ValueError, "NOT_FOUND": LookupError,
             "UNAUTHENTICATED": PermissionError, "PERMISSION_DENIED": PermissionError,
             "UNAVAILABLE": ConnectionError, "DEADLINE_EXCEEDED": TimeoutError,
             "UNIMPLEMENTED": NotImplementedError, "ALREADY_EXISTS": FileExistsError,
             "FAILED_PRECONDITION": RuntimeError, "RESOURCE_EXHAUSTED": RuntimeError, "INTERNAL": RuntimeError}
    for name, builtin in table.items():
        cls = errors.error_class(getattr(grpc.StatusCode, name))
        assert issubclass(cls, builtin) and issubclass(cls, grpc.RpcError), name


def test_unreachable_server_is_a_connection_error():
    c = crirl.Client("127.0.0.1:1", timeout=2)
    with pytest.raises(ConnectionError):
        c.datasets()
    with pytest.raises(errors.Unavailable):
        c.wait_ready(timeout=0.5)


@pytest.mark.parametrize("kwargs, message", [
    ({"criterion": "tr_proj"}, "criterion: 'tr_proj' is not one of tr-proj, tr-heu, tr-opt, me-opt"),
    ({"solver": "fast"}, "solver: 'fast' is not one of auto, reduced, dense"),
    ({"eco_r": "mb"}, "eco_r: 'mb' is not one of model-free, model-based"),
    ({"knn": {"k": 3}}, "knn: unknown key(s) k; valid: neighbors, state_bandwidth"),
])
def test_bad_choices_list_the_valid_values(client, kwargs, message):
    with pytest.raises(ValueError) as e:
        client.submit("sha256:" + "0" * 64, **kwargs)
    assert message in str(e.value)


def test_jobs_state_filter_is_validated(client):
    with pytest.raises(ValueError, match="state: 'DONE' is not one of QUEUED, RUNNING, SUCCEEDED"):
        client.jobs(state="DONE")


def upload_taxi(client, taxi, features=True):
    data = formats.read(str(taxi / "trajectories.csv"), num_states=501, num_actions=6)
    return client.upload(data, features=str(taxi / "features.csv") if features else None,
                         absorbing_state=500, gamma=0.99)


def test_dataclasses_and_string_states(client, taxi):
    info = upload_taxi(client, taxi)
    assert isinstance(info, crirl.DatasetInfo) and info.domain == "finite"
    assert (info.num_states, info.num_actions, info.absorbing_state, info.num_features) == (501, 6, 500, 40)
    longest = max(len(a) for a in formats.read(str(taxi / "trajectories.csv")).actions)
    assert info.num_episodes == 50 and info.horizon == longest and info.gamma == 0.99
    again = upload_taxi(client, taxi)
    assert again.dataset_id == info.dataset_id and again.created is False
    assert client.dataset(info.dataset_id).num_steps == info.num_steps
    job = client.submit(info.dataset_id, eps=0.1, labels={"who": "pytest"})
    assert isinstance(job, crirl.Job) and job.state in ("QUEUED", "RUNNING", "SUCCEEDED")
    assert job.dataset_id == info.dataset_id and job.labels == {"who": "pytest"}
    events = []
    final = client.watch(job.job_id, callback=events.append)
    assert final.state == "SUCCEEDED" and final.succeeded and final.finished and final.progress == 1.0
    assert [e.sequence for e in events] == list(range(1, len(events) + 1))
    assert all(isinstance(e, crirl.JobEvent) and e.state in crirl.JOB_STATES for e in events)
    assert events[-1].state == "SUCCEEDED"
    assert job.job_id in {j.job_id for j in client.jobs(state="SUCCEEDED")}
    assert final.create_time is not None and final.end_time >= final.create_time


def test_failed_job_raises_when_asked_and_names_the_python_fix(client, taxi):
    info = upload_taxi(client, taxi, features=False)  # one-hot features: the ECO-R space is empty
    job = client.submit(info.dataset_id, eps=0.1)
    final = client.watch(job.job_id)
    assert final.state == "FAILED" and "ECO-R space is empty" in final.error_message
    assert final.error_code == "FAILED_PRECONDITION"
    with pytest.raises(crirl.JobFailed) as e:
        client.watch(job.job_id, raise_on_failure=True)
    assert e.value.job.state == "FAILED"
    # The server names what a client sets (spec fields, the dataset's features), never the core's paths ...
    assert "loosen spec.eco_q_tolerance" in final.error_message, final.error_message
    assert "header.finite.state_features" in final.error_message and "spec.eco_r_mode model-based" in final.error_message
    assert "eco_q.relative_tolerance" not in final.error_message
    # ... and the exception names submit()'s and upload()'s keywords for them.
    assert "loosen eco_q_tolerance" in str(e.value) and "upload(features=)" in str(e.value), str(e.value)
    assert "set eco_r model-based" in str(e.value) and "spec." not in str(e.value)


def test_tr_heu_failure_names_the_submit_keyword(client, taxi):
    info = upload_taxi(client, taxi)
    with pytest.raises(crirl.JobFailed) as e:
        client.watch(client.submit(info.dataset_id, eps=0.1, criterion="tr-heu").job_id, raise_on_failure=True)
    assert "raise definiteness_ratio" in str(e.value), str(e.value)


def test_run_and_finite_reward_model_equal_the_server(client, taxi):
    result = client.run(str(taxi / "trajectories.csv"), num_states=501, num_actions=6,
                        features=str(taxi / "features.csv"), absorbing_state=500, eps=0.1)
    model = result.reward_model()
    assert isinstance(model, crirl.TableRewardModel) and model.table.shape == (501, 6)
    s = np.repeat(np.arange(501), 6)
    a = np.tile(np.arange(6), 501)
    np.testing.assert_array_equal(model(s, a), client.evaluate(result.job_id, s, a))


def test_continuous_reward_model_equals_evaluate_reward(client, lqg):
    for knn in ({}, {"penalize": True, "neighbors": 3, "penalty_bandwidth": 0.7},
                {"penalize": True, "state_bandwidth": 0.5, "action_bandwidth": 2.0, "alpha": 0.3}):
        result = client.run(str(lqg / "trajectories.csv"), sigma=[1.0], knn=knn)
        model = result.reward_model()
        assert isinstance(model, crirl.KnnRewardModel)
        rng = np.random.default_rng(5)
        s = rng.uniform(-5, 5, (300, 1))
        a = rng.uniform(-5, 5, (300, 1))
        np.testing.assert_allclose(model(s, a), client.evaluate(result.job_id, s, a), rtol=1e-9, atol=0)


def test_watch_has_no_deadline_by_default(server, client, lqg, tmp_path, cli):
    # A dense-solver job on 1500 samples takes seconds (docs/algorithm.md: 6.5 s for 2000); a client whose unary
    # deadline is 0.5 s still watches it to the end.
    cli("lqg", "generate", "--dim", 1, "--episodes", 15, "--out", tmp_path)
    info = client.upload(str(tmp_path / "trajectories.csv"))
    short = crirl.Client(server, timeout=0.5)
    job = client.submit(info.dataset_id, sigma=[1.0], solver="dense")
    with pytest.raises(TimeoutError):
        short.watch(job.job_id, timeout=0.05)  # an explicit stream deadline still applies
    final = short.watch(job.job_id)
    assert final.state == "SUCCEEDED", final.error_message
    took = (final.end_time - final.start_time).total_seconds()
    assert took > 0.5, f"the job took {took} s: too short to show the stream outlives the 0.5 s deadline"
    short.close()


@pytest.mark.parametrize("name, extra", [
    ("taxi", ["--num-states", 501, "--num-actions", 6, "--absorbing-state", 500]),
    ("lqg", []),
])
def test_same_dataset_id_from_the_cli_and_python(client, server, cli, taxi, lqg, tmp_path, name, extra):
    d = {"taxi": taxi, "lqg": lqg}[name]
    h5 = tmp_path / "data.h5"
    cli("convert", d / "trajectories.csv", h5, *extra[:4])
    for path in (d / "trajectories.csv", h5):
        out = cli("upload", "--server", server, "--quiet", "--trajectories", path, *extra).stdout.strip()
        kwargs = {"num_states": 501, "num_actions": 6, "absorbing_state": 500} if name == "taxi" else {}
        assert client.upload(str(path), **kwargs).dataset_id == out, path


def test_server_model_saved_from_python_is_what_the_cli_evaluates(client, lqg, tmp_path, cli):
    result = client.run(str(lqg / "trajectories.csv"), sigma=[1.0], knn={"penalize": True})
    model = result.reward_model()
    model.save(str(tmp_path / "m.json"))
    rng = np.random.default_rng(9)
    s, a = rng.uniform(-4, 4, (50, 1)), rng.uniform(-4, 4, (50, 1))
    with open(tmp_path / "p.csv", "w") as f:
        f.write("state_0,action_0\n" + "".join(f"{x!r},{y!r}\n" for x, y in zip(s[:, 0], a[:, 0])))
    cli("reward", "eval", "--model", tmp_path / "m.json", "--points", tmp_path / "p.csv", "--out", tmp_path / "r.csv")
    expected = np.loadtxt(tmp_path / "r.csv", delimiter=",", skiprows=1)[:, -1]
    np.testing.assert_array_equal(crirl.RewardModel.load(str(tmp_path / "m.json"))(s, a), model(s, a))
    np.testing.assert_allclose(model(s, a), expected, rtol=1e-9, atol=0)
    np.testing.assert_allclose(client.evaluate(result.job_id, s, a), expected, rtol=1e-9, atol=0)


def test_same_dataset_id_for_a_file_that_declares_gamma(client, server, cli, tmp_path):
    import h5py
    path = tmp_path / "g.h5"
    with h5py.File(path, "w") as h:
        h.attrs["gamma"] = 0.95
        h["episode_0/observations"] = np.array([0, 1, 2])
        h["episode_0/actions"] = np.array([1, 1])
    info = client.upload(str(path))
    assert info.gamma == 0.95
    assert cli("upload", "--server", server, "--quiet", "--trajectories", path).stdout.strip() == info.dataset_id
    # An explicit --gamma still wins over the file's, and a different discount is a different dataset.
    other = cli("upload", "--server", server, "--quiet", "--trajectories", path, "--gamma", "0.9").stdout.strip()
    assert other != info.dataset_id
    assert client.dataset(other).gamma == 0.9

def test_local_solve_uses_the_discount_a_file_declares(cli, lqg, tmp_path):
    path = tmp_path / "lqg.h5"
    cli("convert", lqg / "trajectories.csv", path, "--gamma", "0.95")
    assert "gamma 0.95\n" in cli("solve", "--trajectories", path).stdout
    assert "gamma 0.9\n" in cli("solve", "--trajectories", path, "--gamma", "0.9").stdout


@pytest.mark.parametrize("value", ["0", "-0.5", "1.5", "nan"])
def test_gamma_outside_the_unit_interval_is_refused_by_the_cli(cli, tmp_path, value):
    path = tmp_path / "t.csv"
    path.write_text("episode,t,state,action\n0,0,0,1\n0,1,1,0\n")
    for command in ("solve", "upload"):
        p = cli(command, "--trajectories", path, "--gamma", value, check=False)
        assert p.returncode != 0
        assert f"--gamma: {value} is outside (0, 1]" in p.stderr, p.stderr


def test_evaluate_with_ends_equals_the_cli_with_a_done_column(client, server, cli, tmp_path):
    # Car on the Hill: the expert's episodes end in the absorbing state, so the job's model has terminal
    # rewards (issue 23), and ends= gives what `crirl reward eval-model` gives with a done column.
    cli("car", "generate", "--out", tmp_path / "c", "--episodes", 2, "--grid", 41)
    result = client.run(str(tmp_path / "c" / "trajectories.csv"), gamma=0.95, sigma=[4.0], knn={"penalize": True})
    assert result.terminal is not None and result.terminal["continuing_offset"] != 0
    cli("result", "--server", server, "--job", result.job_id, "--model", tmp_path / "m.json")
    s = np.array([[-0.5, 0.0], [-0.5, 0.0], [-0.5, 0.0], [0.3, 1.0]])
    a = np.array([[4.0], [4.0], [4.0], [-4.0]])
    ends = np.array([0, 1, 2, 1])
    with open(tmp_path / "p.csv", "w") as f:
        f.write("state_0,state_1,action_0,done\n" +
                "".join(f"{x[0]!r},{x[1]!r},{y[0]!r},{e}\n" for x, y, e in zip(s, a, ends)))
    cli("reward", "eval-model", "--model", tmp_path / "m.json", "--points", tmp_path / "p.csv",
        "--out", tmp_path / "r.csv")
    expected = np.loadtxt(tmp_path / "r.csv", delimiter=",", skiprows=1)[:, -1]
    got = client.evaluate(result.job_id, s, a, ends=ends)
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)
    plain = client.evaluate(result.job_id, s, a)
    np.testing.assert_allclose(got[0], plain[0] + result.terminal["continuing_offset"], rtol=1e-12)
    assert not np.allclose(got, plain)
    with pytest.raises(ValueError, match=r"query_ends: 1 values, expected 0 or 4"):
        client.evaluate(result.job_id, s, a, ends=[1])
    with pytest.raises(ValueError, match=r"query_ends\[2\]: 7 is out of range"):
        client.evaluate(result.job_id, s, a, ends=[0, 1, 7, 0])
    with pytest.raises(ValueError, match="ends: expected a 1-D array of integers"):
        client.evaluate(result.job_id, s, a, ends=[0.5, 1, 2, 0])


def test_result_carries_the_heldout_diagnostic(client, lqg):
    # The diagnostic (issue 23) through Diagnostics.holdout: the same numbers as the summary JSON.
    result = client.run(str(lqg / "trajectories.csv"), sigma=[1.0], knn={"penalize": True})
    h = result.holdout
    assert h is not None and h["folds"] == 2 and h["available"], h
    j = result.diagnostics["holdout"]
    assert h["verdict"] == j["verdict"] and "held-out data" in h["verdict"]
    assert h["optimum_at_expert"] == j["optimum_at_expert"]
    np.testing.assert_array_equal(h["heldout_gradient"], np.array(j["heldout_gradient"]))
    np.testing.assert_array_equal(h["in_sample_hessian_eigenvalues"], np.array(j["in_sample_hessian_eigenvalues"]))
    assert h["heldout_gradient"].shape == result.theta.shape



def test_bootstrap_intervals_as_numpy_arrays(client, taxi, lqg):
    # Issue 25: finite intervals line up with `visited`, EvaluateReward returns them per query, and the
    # continuous intervals line up with the support points; same seed -> the same bits.
    result = client.run(str(taxi / "trajectories.csv"), num_states=501, num_actions=6,
                        features=str(taxi / "features.csv"), absorbing_state=500, eps=0.1,
                        bootstrap=4, bootstrap_level=0.8, seed=3)
    assert result.bootstrap["replicates"] == 4 and result.bootstrap["level"] == 0.8
    assert result.lower.shape == result.upper.shape == (len(result.visited),)
    seen = ~np.isnan(result.lower)
    assert seen.any() and np.all(result.lower[seen] <= result.upper[seen])
    assert np.all((result.visited_fraction >= 0) & (result.visited_fraction <= 1))
    s, a = result.visited[:, 0].astype(int), result.visited[:, 1].astype(int)
    rewards, lower, upper = client.evaluate(result.job_id, s, a, intervals=True)
    np.testing.assert_array_equal(lower, result.lower)
    np.testing.assert_array_equal(upper, result.upper)
    again = client.run(str(taxi / "trajectories.csv"), num_states=501, num_actions=6,
                       features=str(taxi / "features.csv"), absorbing_state=500, eps=0.1,
                       bootstrap=4, bootstrap_level=0.8, seed=3)
    np.testing.assert_array_equal(again.lower, result.lower)
    plain = client.run(str(lqg / "trajectories.csv"), sigma=[1.0])
    assert plain.lower is None and plain.bootstrap is None
    with pytest.raises(ValueError, match="bootstrap"):
        client.evaluate(plain.job_id, np.zeros((2, 1)), np.zeros((2, 1)), intervals=True)
    cont = client.run(str(lqg / "trajectories.csv"), sigma=[1.0], bootstrap=3, seed=1)
    assert cont.lower.shape == (len(cont.values),)
    q = np.linspace(-2, 2, 7).reshape(-1, 1)
    r, lo, hi = client.evaluate(cont.job_id, q, np.zeros_like(q), intervals=True)
    assert np.all(lo <= hi) and r.shape == lo.shape == (7,)
    with pytest.raises(crirl.errors.InvalidArgument, match="spec.bootstrap_level"):
        client.submit(plain_dataset(client, lqg), sigma=[1.0], bootstrap=3, bootstrap_level=1.0)


def plain_dataset(client, lqg):
    return client.upload(str(lqg / "trajectories.csv")).dataset_id

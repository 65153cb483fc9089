#!/usr/bin/env python3
"""The `crirl` Python package (client/python) against a real crirl_server.

Finite: a 3-state chain uploaded from numpy arrays, a job watched with a
callback, the reward table as a numpy array equal to EvaluateReward at every
pair. Readers: the Minari HDF5, imitation npz and JSONL fixtures of
make_fixtures.py upload to the same content-addressed dataset id as the CSV
(same data, bit for bit). Continuous: a 1-D LQG-like dataset with a linear
Gaussian policy; with one neighbour the kNN reward at the support points is
the model's values. Store management: list and delete datasets and jobs.

Usage: python_package_test.py FIXTURE_DIR HOST:PORT
Prints "N passed, M failed"; exits non-zero on failure.
"""
import sys

import grpc
import numpy as np

import crirl
from crirl import Client, formats
from crirl.v1 import crirl_pb2 as pb
from checks import check, run

FIXTURES, ADDRESS = sys.argv[1], sys.argv[2]


def chain(num_episodes=20, horizon=10, seed=7):
    rng = np.random.default_rng(seed)
    states, actions, rewards = [], [], []
    for _ in range(num_episodes):
        s = 0
        for _ in range(horizon):
            a = int(rng.random() < 0.9)
            states.append(s)
            actions.append(a)
            rewards.append(1.0 if s == 2 else 0.0)
            s = min(s + 1, 2) if a == 1 else max(s - 1, 0)
    return np.array(states), np.array(actions), np.array(rewards), [horizon] * num_episodes


def main():
    client = Client(ADDRESS, timeout=60)
    client.wait_ready()

    # ---- finite, from arrays
    s, a, r, lengths = chain()
    info = client.upload_arrays(s, a, episode_lengths=lengths, rewards=r, num_states=3, num_actions=2,
                                gamma=0.9)
    check("upload-arrays", info.num_steps == 200 and info.num_episodes == 20, str(info))
    job = client.submit(info.dataset_id, eps=0.0, eco_r="model-based", solver="reduced")
    events = []
    final = client.watch(job.job_id, callback=events.append)
    check("watch-callback", len(events) > 0 and [e.sequence for e in events] == list(range(1, len(events) + 1)),
          str([e.sequence for e in events]))
    check("job-succeeded", final.state == "SUCCEEDED" and crirl.state_name(pb.JOB_STATE_SUCCEEDED) == "SUCCEEDED",
          f"{final.state} {final.error_message}")
    res = client.result(job.job_id)
    check("table-shape", res.reward_table is not None and res.reward_table.shape == (3, 2), str(res.reward_table))
    pairs_s = np.repeat(np.arange(3), 2)
    pairs_a = np.tile(np.arange(2), 3)
    ev = client.evaluate(job.job_id, pairs_s, pairs_a)
    check("evaluate-equals-table", np.array_equal(ev, res.reward_table.ravel()), f"{ev} vs {res.reward_table}")
    check("visited-in-table", len(res.visited) > 0 and all(
        res.reward_table[int(v[0]), int(v[1])] == v[2] for v in res.visited), str(res.visited))
    check("diagnostics", res.diagnostics.get("eco_q", {}).get("policy_rank", 0) > 0 and res.singular_values.size > 0,
          str(res.diagnostics)[:200])

    # ---- readers: the same data from every format gives the same dataset id.
    ids = {}
    for name in ("finite.csv", "finite_minari.h5", "finite.npz", "finite_steps.jsonl", "finite_d4rl.hdf5"):
        try:
            ids[name] = client.upload(f"{FIXTURES}/{name}", num_states=10, num_actions=3, gamma=0.95).dataset_id
        except Exception as e:  # noqa: BLE001
            ids[name] = repr(e)
    check("same-id-every-format", len(set(ids.values())) == 1 and ids["finite.csv"].startswith("sha256:"), str(ids))
    gym = client.upload(f"{FIXTURES}/finite_gym.csv", num_states=10, num_actions=3, gamma=0.95,
                        columns={"episode": "episode_id", "t": "step", "state": "observation",
                                 "done": "terminated", "-": "truncated"})
    check("column-mapping", gym.dataset_id == ids["finite.csv"], gym.dataset_id)
    try:
        formats.read(f"{FIXTURES}/dict_obs.h5")
        check("dict-obs-refused", False, "read a Dict observation space")
    except formats.FormatError as e:
        check("dict-obs-refused", "position" in str(e), str(e))

    # ---- continuous: 1-D LQG-like, linear Gaussian policy a = -0.5 s + N(0, 0.1^2).
    rng = np.random.default_rng(3)
    st, ac, rw, lens = [], [], [], []
    for _ in range(10):
        x = rng.uniform(-2, 2)
        for _ in range(15):
            u = -0.5 * x + 0.1 * rng.normal()
            st.append([x])
            ac.append([u])
            rw.append(-(x * x + u * u))
            x = x + u
        lens.append(15)
    cinfo = client.upload_arrays(np.array(st), np.array(ac), episode_lengths=lens, rewards=np.array(rw), gamma=0.9)
    check("upload-continuous", cinfo.domain == "continuous" and cinfo.num_steps == 150, str(cinfo))
    cjob = client.submit(cinfo.dataset_id, sigma=[0.1], knn={"neighbors": 1})
    cfinal = client.watch(cjob.job_id)
    check("continuous-succeeded", cfinal.state == "SUCCEEDED", f"{cfinal.state} {cfinal.error_message}")
    if cfinal.succeeded:
        cres = client.result(cjob.job_id)
        check("model-arrays", cres.support_states.shape == (150, 1) and cres.values.shape == (150,),
              f"{None if cres.support_states is None else cres.support_states.shape}")
        cev = client.evaluate(cjob.job_id, cres.support_states, cres.support_actions)
        check("1nn-at-support-is-value", np.array_equal(cev, cres.values), f"{cev[:3]} vs {cres.values[:3]}")
        check("theta", cres.theta.shape == (1,) and abs(cres.theta[0] + 0.5) < 0.1, str(cres.theta))
    # The Gaussian RBF policy (eq. 5.8): 4 centres on the data's range plus the bias.
    rjob = client.submit(cinfo.dataset_id, rbf={"centres_per_dim": 4, "sigma": 0.1, "bias": True},
                         knn={"neighbors": 1}, bc_l2=1e-6)
    rfinal = client.watch(rjob.job_id)
    check("rbf-succeeded", rfinal.state == "SUCCEEDED", f"{rfinal.state} {rfinal.error_message}")
    if rfinal.succeeded:
        rres = client.result(rjob.job_id)
        check("rbf-theta", rres.theta.shape == (5,), str(rres.theta))

    # ---- store management
    listed = {d.dataset_id for d in client.datasets()}
    check("list-datasets", {info.dataset_id, cinfo.dataset_id, ids["finite.csv"]} <= listed, str(listed))
    client.delete_job(job.job_id)
    check("delete-job", job.job_id not in {j.job_id for j in client.jobs()}, "job still listed")
    client.delete_dataset(ids["finite.csv"])
    check("delete-dataset", ids["finite.csv"] not in {d.dataset_id for d in client.datasets()}, "still listed")
    try:
        client.upload_arrays(s, a, episode_lengths=lengths, num_states=3, num_actions=2, gamma=1.5)
        check("bad-gamma", False, "gamma 1.5 accepted")
    except grpc.RpcError as e:
        check("bad-gamma", e.code() == grpc.StatusCode.INVALID_ARGUMENT and "gamma" in e.details(), e.details())
    client.close()


if __name__ == "__main__":
    run(main)

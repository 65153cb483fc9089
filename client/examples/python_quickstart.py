#!/usr/bin/env python3
"""Notebook-style walk through the crirl Python client (run cell by cell, or
as a script against a running server):

    build/server/crirl_server --listen 127.0.0.1:50051 --store /tmp/crirl.db &
    build/client/crirl taxi generate --episodes 50 --eps 0.1 --out /tmp/taxi
    PYTHONPATH=build/client/python python3 client/examples/python_quickstart.py \
        /tmp/taxi/trajectories.csv localhost:50051

The trajectory file may be any format crirl reads (CSV, Minari/D4RL HDF5,
imitation npz, JSONL). The policy's state features are the thesis's 40 Taxi
features that `crirl taxi generate` writes next to the trajectories
(features.csv; a third argument names another file): with one-hot features
50 episodes leave no reward space for CR-IRL to choose from.
"""
import os
import sys

import numpy as np

from crirl import Client, formats

path = sys.argv[1] if len(sys.argv) > 1 else "/tmp/taxi/trajectories.csv"
address = sys.argv[2] if len(sys.argv) > 2 else "localhost:50051"
features_path = sys.argv[3] if len(sys.argv) > 3 else os.path.join(os.path.dirname(path), "features.csv")

# %% Read the demonstrations into numpy arrays (one array per episode), and
# the policy's state features (501 x 40).
data = formats.read(path, num_states=501, num_actions=6)
features = formats.read_features(features_path, num_states=501)
print(f"{len(data.states)} episodes, {data.num_steps} steps, finite={data.finite}, "
      f"features {features.shape}")

# %% Upload (content-addressed: the same data always get the same id, from
# this client and from `crirl upload` alike).
client = Client(address)
client.wait_ready()
info = client.upload(data, features=features, absorbing_state=500, gamma=0.99)
print("dataset", info.dataset_id, "created" if info.created else "already stored")

# %% Submit a CR-IRL job and watch its phases (no deadline: a long job is
# watched to its end; a FAILED job raises crirl.JobFailed with the message).
job = client.submit(info.dataset_id, eps=0.1)
final = client.watch(job.job_id, callback=lambda e: print(f"  {e.phase:<12} {e.progress:5.2f} {e.message}"),
                     raise_on_failure=True)
print("job", final.job_id, final.state)

# %% The recovered reward as a numpy table, and the greedy action per state.
result = client.result(job.job_id)
table = result.reward_table            # num_states x num_actions
print("reward table", table.shape, "first singular values", result.singular_values[:5])
print("greedy actions of states 0..9:", np.argmax(table[:10], axis=1))

# %% The same reward locally (no server needed), on numpy batches, and on
# the server for comparison.
model = result.reward_model()
states, actions = np.zeros(6, dtype=int), np.arange(6)
print("R(0, a) =", model(states, actions))
assert np.array_equal(model(states, actions), client.evaluate(job.job_id, states, actions))
client.close()

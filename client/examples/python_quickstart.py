#!/usr/bin/env python3
"""Notebook-style walk through the crirl Python client (run cell by cell, or
as a script against a running server):

    build/server/crirl_server --listen 127.0.0.1:50051 --store /tmp/crirl.db &
    build/client/crirl taxi generate --episodes 50 --eps 0.1 --out /tmp/taxi
    PYTHONPATH=build/client/python python3 client/examples/python_quickstart.py \
        /tmp/taxi/trajectories.csv localhost:50051

The trajectory file may be any format crirl reads (CSV, Minari/D4RL HDF5,
imitation npz, JSONL).
"""
import sys

import numpy as np

from crirl import Client, formats, state_name

path = sys.argv[1] if len(sys.argv) > 1 else "/tmp/taxi/trajectories.csv"
address = sys.argv[2] if len(sys.argv) > 2 else "localhost:50051"

# %% Read the demonstrations into numpy arrays (one array per episode).
data = formats.read(path, num_states=501, num_actions=6)
print(f"{len(data.states)} episodes, {data.num_steps} steps, finite={data.finite}")

# %% Upload (content-addressed: the same data always get the same id).
client = Client(address)
client.wait_ready()
info = client.upload(data, absorbing_state=500, gamma=0.99)
print("dataset", info.dataset_id)

# %% Submit a CR-IRL job and watch its phases.
job = client.submit(info.dataset_id, eps=0.1, criterion="tr-heu")
final = client.watch(job.job_id, callback=lambda e: print(f"  {e.phase:<12} {e.progress:5.2f} {e.message}"))
print("job", job.job_id, state_name(final.state), final.error.message)

# %% The recovered reward as a numpy table, and the greedy action per state.
if state_name(final.state) == "SUCCEEDED":
    result = client.result(job.job_id)
    table = result.reward_table            # num_states x num_actions
    print("reward table", table.shape, "first singular values", result.singular_values[:5])
    print("greedy actions of states 0..9:", np.argmax(table[:10], axis=1))
    # Query the stored reward without downloading it.
    print("R(0, a) =", client.evaluate(job.job_id, np.zeros(6, dtype=int), np.arange(6)))
client.close()

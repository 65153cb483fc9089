"""crirl.Client against a crirl_server with --auth-tokens-file: the token
goes in the authorization metadata (argument or $CRIRL_TOKEN), a missing or
wrong token is UNAUTHENTICATED, another tenant's dataset is NOT_FOUND.
Usage: python_tokens_test.py ADDRESS TOKEN_A TOKEN_B"""
import os
import sys

import grpc
import numpy as np

from crirl import Client
from checks import check, finish

ADDRESS, TOKEN_A, TOKEN_B = sys.argv[1:4]


def code_of(fn):
    try:
        fn()
        return grpc.StatusCode.OK
    except grpc.RpcError as e:
        return e.code()


os.environ.pop("CRIRL_TOKEN", None)
anonymous = Client(ADDRESS, timeout=30)
check("no-token", code_of(anonymous.datasets) == grpc.StatusCode.UNAUTHENTICATED)
wrong = Client(ADDRESS, timeout=30, token="not-a-token-of-this-server")
check("wrong-token", code_of(wrong.datasets) == grpc.StatusCode.UNAUTHENTICATED)

a = Client(ADDRESS, timeout=30, token=TOKEN_A)
states = np.array([0, 1, 2, 1] * 5)
actions = np.array([1, 1, 0, 0] * 5)
info = a.upload_arrays(states, actions, episode_lengths=[4] * 5, num_states=3, num_actions=2,
                       gamma=0.9)
check("upload-with-token", info.num_steps == 20 and info.tenant == "a", str(info))
check("own-list", [d.dataset_id for d in a.datasets()] == [info.dataset_id])

os.environ["CRIRL_TOKEN"] = TOKEN_B
b = Client(ADDRESS, timeout=30)  # the token from the environment
check("env-token", code_of(b.datasets) == grpc.StatusCode.OK)
check("other-tenant-list", b.datasets() == [], str(b.datasets()))
check("other-tenant-dataset",
      code_of(lambda: b.stub.GetDataset(__import__("crirl.v1.crirl_pb2", fromlist=["x"]).GetDatasetRequest(
          dataset_id=info.dataset_id), timeout=30)) == grpc.StatusCode.NOT_FOUND)
check("other-tenant-submit", code_of(lambda: b.submit(info.dataset_id)) == grpc.StatusCode.NOT_FOUND)
finish()

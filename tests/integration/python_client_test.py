#!/usr/bin/env python3
"""Drives a real crirl_server over gRPC from Python (generated stubs).

Uploads a small finite dataset (a 3-state chain MDP with a mostly
deterministic expert, 20 episodes) in several chunks, submits a job, waits
for it with WatchJob, downloads the result with GetResult and checks that
EvaluateReward agrees with the table. Also checks grpc.health.v1 Check
(called generically: the request is the empty message, the response
{status: SERVING} encodes as b"\\x08\\x01") and that gamma = 1.5 is refused
with INVALID_ARGUMENT naming "gamma".

With CA_FILE TOKEN_A TOKEN_B (a server with --tls_cert and
--auth_tokens_file) it instead checks the secure round trip: TLS channel +
bearer token upload and list, UNAUTHENTICATED without a token, and tenant B
seeing NOT_FOUND for tenant A's dataset.

Usage: python_client_test.py STUBS_DIR HOST:PORT [CA_FILE TOKEN_A TOKEN_B]
Prints "N passed, M failed"; exits non-zero on failure.
"""
import random
import sys

sys.path.insert(0, sys.argv[1])
ADDRESS = sys.argv[2]

import grpc  # noqa: E402
from crirl.v1 import crirl_pb2 as pb  # noqa: E402
from crirl.v1 import crirl_pb2_grpc as pb_grpc  # noqa: E402
from checks import check, run  # noqa: E402

NUM_STATES, NUM_ACTIONS, EPISODES, HORIZON = 3, 2, 20, 10
TIMEOUT = 60


def chain_steps(seed=7):
    """Action 1 moves right (capped at the last state), action 0 left; the
    expert takes action 1 with probability 0.9."""
    rng = random.Random(seed)
    steps = []
    for ep in range(EPISODES):
        s = 0
        for t in range(HORIZON):
            a = 1 if rng.random() < 0.9 else 0
            steps.append(pb.FiniteStep(episode=ep, t=t, state=s, action=a,
                                       reward=1.0 if s == NUM_STATES - 1 else 0.0))
            s = min(s + 1, NUM_STATES - 1) if a == 1 else max(s - 1, 0)
    return steps


def upload_requests(gamma, steps, chunks=3):
    header = pb.DatasetHeader(
        finite=pb.FiniteDomain(num_states=NUM_STATES, num_actions=NUM_ACTIONS),
        gamma=gamma, horizon=HORIZON, metadata={"source": "python_client_test"})
    yield pb.UploadDatasetRequest(header=header)
    size = (len(steps) + chunks - 1) // chunks
    for i in range(0, len(steps), size):
        yield pb.UploadDatasetRequest(chunk=pb.StepChunk(finite_steps=steps[i:i + size]))


def secure_main(ca_file, token_a, token_b):
    with open(ca_file, "rb") as f:
        creds = grpc.ssl_channel_credentials(root_certificates=f.read())
    channel = grpc.secure_channel(ADDRESS, creds)
    grpc.channel_ready_future(channel).result(timeout=TIMEOUT)
    stub = pb_grpc.CrIrlStub(channel)
    auth_a = [("authorization", "Bearer " + token_a)]
    auth_b = [("authorization", "Bearer " + token_b)]
    up = stub.UploadDataset(upload_requests(0.9, chain_steps()), timeout=TIMEOUT, metadata=auth_a)
    check("tls-upload", up.dataset.dataset_id.startswith("sha256:") and up.dataset.tenant == "a",
          str(up.dataset.tenant))
    listed = stub.ListDatasets(pb.ListDatasetsRequest(), timeout=TIMEOUT, metadata=auth_a)
    check("tls-list", len(listed.datasets) == 1, str(len(listed.datasets)))
    try:
        stub.ListDatasets(pb.ListDatasetsRequest(), timeout=TIMEOUT)
        check("tls-no-token", False, "listing without a token succeeded")
    except grpc.RpcError as e:
        check("tls-no-token", e.code() == grpc.StatusCode.UNAUTHENTICATED, f"{e.code()}")
    try:
        stub.GetDataset(pb.GetDatasetRequest(dataset_id=up.dataset.dataset_id), timeout=TIMEOUT,
                        metadata=auth_b)
        check("tls-other-tenant", False, "tenant b read tenant a's dataset")
    except grpc.RpcError as e:
        check("tls-other-tenant", e.code() == grpc.StatusCode.NOT_FOUND, f"{e.code()}")


def main():
    if len(sys.argv) > 5:
        secure_main(sys.argv[3], sys.argv[4], sys.argv[5])
        return
    channel = grpc.insecure_channel(ADDRESS)
    grpc.channel_ready_future(channel).result(timeout=TIMEOUT)
    stub = pb_grpc.CrIrlStub(channel)

    # Health, generically (no grpc_health module needed).
    check_health = channel.unary_unary("/grpc.health.v1.Health/Check",
                                       request_serializer=lambda b: b,
                                       response_deserializer=lambda b: b)
    try:
        reply = check_health(b"", timeout=TIMEOUT)
        check("health", reply == b"\x08\x01", f"response bytes {reply!r}")
    except grpc.RpcError as e:
        check("health", False, f"{e.code()}: {e.details()}")

    # Server reflection (v1alpha), generically: a ServerReflectionRequest with
    # list_services = "" (field 7, length-delimited) must list our service.
    reflect = channel.stream_stream(
        "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo",
        request_serializer=lambda b: b, response_deserializer=lambda b: b)
    try:
        replies = list(reflect(iter([b"\x3a\x00"]), timeout=TIMEOUT))
        check("reflection lists crirl.v1.CrIrl",
              len(replies) == 1 and b"crirl.v1.CrIrl" in replies[0], f"replies {replies!r}")
    except grpc.RpcError as e:
        check("reflection lists crirl.v1.CrIrl", False, f"{e.code()}: {e.details()}")

    steps = chain_steps()
    up = stub.UploadDataset(upload_requests(0.9, steps), timeout=TIMEOUT)
    ds = up.dataset
    check("upload-id", ds.dataset_id.startswith("sha256:"), ds.dataset_id)
    check("upload-steps", ds.num_steps == len(steps) and ds.num_episodes == EPISODES,
          f"{ds.num_episodes} episodes, {ds.num_steps} steps")
    # Other chunking, same content: same id, not created again.
    again = stub.UploadDataset(upload_requests(0.9, steps, chunks=7), timeout=TIMEOUT)
    check("upload-idempotent", again.dataset.dataset_id == ds.dataset_id and not again.created,
          f"{again.dataset.dataset_id} created={again.created}")
    got = stub.GetDataset(pb.GetDatasetRequest(dataset_id=ds.dataset_id), timeout=TIMEOUT)
    check("get-dataset", got.num_steps == len(steps), str(got.num_steps))

    try:
        stub.UploadDataset(upload_requests(1.5, steps), timeout=TIMEOUT)
        check("bad-gamma", False, "upload with gamma 1.5 succeeded")
    except grpc.RpcError as e:
        check("bad-gamma", e.code() == grpc.StatusCode.INVALID_ARGUMENT and "gamma" in e.details(),
              f"{e.code()}: {e.details()}")

    # Model-based ECO-R: with a tabular policy the model-free ECO-R are
    # exactly zero (Q - V = 0 on the expert's support; docs/algorithm.md), and
    # the reduced solver says so instead of returning round-off.
    spec = pb.JobSpec(dataset_id=ds.dataset_id, boltzmann=pb.BoltzmannPolicySpec(eps=0.0),
                      criterion=pb.CRITERION_TR_PROJ, eco_r_mode=pb.ECO_R_MODE_MODEL_BASED,
                      solver=pb.SOLVER_PATH_REDUCED, labels={"test": "python"})
    job = stub.SubmitJob(pb.SubmitJobRequest(spec=spec, request_id="py-1"), timeout=TIMEOUT)
    check("submit", job.job_id != "" and job.state in (pb.JOB_STATE_QUEUED, pb.JOB_STATE_RUNNING),
          str(job))

    last = None
    sequences = []
    for event in stub.WatchJob(pb.WatchJobRequest(job_id=job.job_id), timeout=TIMEOUT):
        sequences.append(event.sequence)
        last = event
    check("watch-succeeded", last is not None and last.state == pb.JOB_STATE_SUCCEEDED,
          str(last))
    check("watch-sequence", sequences == list(range(1, len(sequences) + 1)), str(sequences))
    final = stub.GetJob(pb.GetJobRequest(job_id=job.job_id), timeout=TIMEOUT)
    check("get-job", final.state == pb.JOB_STATE_SUCCEEDED,
          f"{pb.JobState.Name(final.state)} {final.error.message}")
    if final.state != pb.JOB_STATE_SUCCEEDED:
        return

    header = None
    table = {}
    chunks = 0
    for chunk in stub.GetResult(pb.GetResultRequest(job_id=job.job_id, rows_per_chunk=2),
                                timeout=TIMEOUT):
        chunks += 1
        if chunk.HasField("header"):
            check("header-first", header is None and chunks == 1, "header not first / twice")
            header = chunk.header
        else:
            rows = chunk.table_rows
            for i, row in enumerate(rows.rows):
                table[rows.first_state + i] = list(row.values)
    check("result-header", header is not None and header.job_id == job.job_id
          and header.num_states == NUM_STATES and header.num_actions == NUM_ACTIONS,
          str(header))
    check("result-chunks", chunks == 1 + (NUM_STATES + 1) // 2, f"{chunks} chunks")
    check("table-shape", sorted(table) == list(range(NUM_STATES))
          and all(len(r) == NUM_ACTIONS for r in table.values()), str(table))
    if header is not None:
        check("diagnostics", header.diagnostics.num_pairs > 0 and header.diagnostics.summary_json,
              str(header.diagnostics))

    states = [s for s in range(NUM_STATES) for _ in range(NUM_ACTIONS)]
    actions = [a for _ in range(NUM_STATES) for a in range(NUM_ACTIONS)]
    ev = stub.EvaluateReward(pb.EvaluateRewardRequest(job_id=job.job_id, states=states,
                                                      actions=actions), timeout=TIMEOUT)
    want = [table.get(s, [None] * NUM_ACTIONS)[a] for s, a in zip(states, actions)]
    check("evaluate-equals-table", list(ev.rewards) == want, f"{list(ev.rewards)} vs {want}")
    if header is not None:
        visited_ok = all(table[v.state][v.action] == v.reward for v in header.visited_rewards)
        check("visited-in-table", len(header.visited_rewards) > 0 and visited_ok,
              str(list(header.visited_rewards)))

    try:
        stub.GetJob(pb.GetJobRequest(job_id="job-0000000000000000"), timeout=TIMEOUT)
        check("unknown-job", False, "GetJob of an unknown id succeeded")
    except grpc.RpcError as e:
        check("unknown-job", e.code() == grpc.StatusCode.NOT_FOUND, f"{e.code()}")


if __name__ == "__main__":
    run(main)

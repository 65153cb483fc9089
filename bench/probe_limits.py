"""The attacker's and operator's probes of issue 22, re-measured against a
running crirl_server with tokens (bench/probe_limits.sh starts it):

  tokens   12 RPCs x 12 kinds of bad token: every call must be UNAUTHENTICATED
           (or refused by the gRPC client library before it is sent) and
           must leave nothing behind;
  watch    N WatchJob streams of one tenant on one QUEUED job: how many open,
           how many are RESOURCE_EXHAUSTED, the server's thread count;
  uploads  N concurrent uploads of SIZE MB by one tenant: accepted, refused
           (RESOURCE_EXHAUSTED), stored, the server's peak RSS.

Usage: probe_limits.py ADDRESS SERVER_PID TOKEN_A TOKEN_B [--streams 600]
       [--uploads 64] [--upload-mb 9]
Prints one line per figure; exits 1 when a probe sees a server fault
(INTERNAL, UNKNOWN, UNAVAILABLE, a crash) or a bad token that is accepted."""
import argparse
import collections
import os
import sys
import threading
import time

os.environ.setdefault("GRPC_VERBOSITY", "NONE")  # the library's own refusals, counted below
import grpc

from crirl.v1 import crirl_pb2 as pb
from crirl.v1 import crirl_pb2_grpc as rpc


def proc_status(pid, key):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith(key + ":"):
                return line.split()[1]
    return "?"


def code_of(call):
    try:
        result = call()
        if hasattr(result, "__iter__") and not hasattr(result, "ListFields"):
            for _ in result:
                break
        return "OK"
    except grpc.RpcError as e:
        return e.code().name
    except ValueError as e:  # metadata the library refuses to send
        return "CLIENT_REFUSED"


def upload_requests(tenant_tag, steps, num_states=50):
    header = pb.UploadDatasetRequest(header=pb.DatasetHeader(
        metadata={"probe": tenant_tag}, gamma=0.9,
        finite=pb.FiniteDomain(num_states=num_states, num_actions=4)))
    yield header
    chunk = pb.StepChunk()
    for i in range(steps):
        s = chunk.finite_steps.add()
        s.episode = i // 100
        s.t = i % 100
        s.state = (i * 7 + i // 100) % num_states
        s.action = i % 4
        if len(chunk.finite_steps) == 20000:
            yield pb.UploadDatasetRequest(chunk=chunk)
            chunk = pb.StepChunk()
    if len(chunk.finite_steps):
        yield pb.UploadDatasetRequest(chunk=chunk)


def continuous_requests(steps):
    yield pb.UploadDatasetRequest(header=pb.DatasetHeader(
        gamma=0.99, continuous=pb.ContinuousDomain(state_dim=1, action_dim=1)))
    chunk = pb.StepChunk()
    for i in range(steps):
        s = chunk.continuous_steps.add()
        s.episode = i // 100
        s.t = i % 100
        x = ((i * 2654435761) % 1000003) / 1000003.0 - 0.5
        s.state.append(x)
        s.action.append(-0.5 * x + 0.01 * (((i * 40503) % 1009) / 1009.0 - 0.5))
        if len(chunk.continuous_steps) == 20000:
            yield pb.UploadDatasetRequest(chunk=chunk)
            chunk = pb.StepChunk()
    if len(chunk.continuous_steps):
        yield pb.UploadDatasetRequest(chunk=chunk)


def probe_tokens(stub, good, job_id, dataset_id, faults):
    long_token = "x" * 5000
    kinds = collections.OrderedDict([
        ("none", None),
        ("empty", [("authorization", "")]),
        ("bearer-only", [("authorization", "Bearer ")]),
        ("wrong", [("authorization", "Bearer " + "0" * 32)]),
        ("no-scheme", [("authorization", good)]),
        ("basic-scheme", [("authorization", "Basic " + good)]),
        ("scheme-only-token", [("authorization", "Bearer Bearer " + good)]),
        ("truncated", [("authorization", "Bearer " + good[:-1])]),
        ("extended", [("authorization", "Bearer " + good + "0")]),
        ("too-long", [("authorization", "Bearer " + long_token)]),
        ("two-headers", [("authorization", "Bearer " + "0" * 32),
                         ("authorization", "Bearer " + "1" * 32)]),
        ("control-bytes", [("authorization", "Bearer \x01\x02" + good)]),
    ])
    rpcs = collections.OrderedDict([
        ("UploadDataset", lambda md: stub.UploadDataset(upload_requests("tok", 200), metadata=md, timeout=10)),
        ("GetDataset", lambda md: stub.GetDataset(pb.GetDatasetRequest(dataset_id=dataset_id), metadata=md, timeout=10)),
        ("ListDatasets", lambda md: stub.ListDatasets(pb.ListDatasetsRequest(), metadata=md, timeout=10)),
        ("DeleteDataset", lambda md: stub.DeleteDataset(pb.DeleteDatasetRequest(dataset_id=dataset_id), metadata=md, timeout=10)),
        ("SubmitJob", lambda md: stub.SubmitJob(pb.SubmitJobRequest(spec=pb.JobSpec(dataset_id=dataset_id)), metadata=md, timeout=10)),
        ("GetJob", lambda md: stub.GetJob(pb.GetJobRequest(job_id=job_id), metadata=md, timeout=10)),
        ("ListJobs", lambda md: stub.ListJobs(pb.ListJobsRequest(), metadata=md, timeout=10)),
        ("CancelJob", lambda md: stub.CancelJob(pb.CancelJobRequest(job_id=job_id), metadata=md, timeout=10)),
        ("DeleteJob", lambda md: stub.DeleteJob(pb.DeleteJobRequest(job_id=job_id), metadata=md, timeout=10)),
        ("WatchJob", lambda md: stub.WatchJob(pb.WatchJobRequest(job_id=job_id), metadata=md, timeout=10)),
        ("GetResult", lambda md: stub.GetResult(pb.GetResultRequest(job_id=job_id), metadata=md, timeout=10)),
        ("EvaluateReward", lambda md: stub.EvaluateReward(pb.EvaluateRewardRequest(job_id=job_id, states=[0], actions=[0]), metadata=md, timeout=10)),
    ])
    tally = collections.Counter()
    for rpc_name, call in rpcs.items():
        for kind, md in kinds.items():
            code = code_of(lambda: call(md))
            tally[code] += 1
            if code not in ("UNAUTHENTICATED", "CLIENT_REFUSED"):
                faults.append(f"tokens: {rpc_name} with a {kind} token -> {code}")
    print(f"tokens: {len(rpcs)} RPCs x {len(kinds)} kinds = {sum(tally.values())} calls: "
          + ", ".join(f"{k} {v}" for k, v in sorted(tally.items())))


def probe_watch(stub, md, job_id, pid, n, faults):
    threads_before = int(proc_status(pid, "Threads"))
    calls, lock = [], threading.Lock()
    tally = collections.Counter()
    opened = threading.Semaphore(0)

    def watch():
        call = stub.WatchJob(pb.WatchJobRequest(job_id=job_id), metadata=md, timeout=120)
        with lock:
            calls.append(call)
        try:
            for _ in call:
                opened.release()  # the first event: the stream is open
                break
            with lock:
                tally["OPEN"] += 1
            for _ in call:
                pass
        except grpc.RpcError as e:
            if e.code() != grpc.StatusCode.CANCELLED:
                with lock:
                    tally[e.code().name] += 1
                opened.release()

    workers = [threading.Thread(target=watch, daemon=True) for _ in range(n)]
    t0 = time.time()
    for w in workers:
        w.start()
    for _ in range(n):
        if not opened.acquire(timeout=60):
            faults.append("watch: a stream neither opened nor failed within 60 s")
            break
    time.sleep(0.5)
    threads_during = int(proc_status(pid, "Threads"))
    print(f"watch: {n} WatchJob streams of one tenant in {time.time() - t0:.1f} s: "
          + ", ".join(f"{k} {v}" for k, v in sorted(tally.items()))
          + f"; server threads {threads_before} before, {threads_during} with them open")
    for k in tally:
        if k not in ("OPEN", "RESOURCE_EXHAUSTED"):
            faults.append(f"watch: {tally[k]} streams ended {k}")
    with lock:
        for c in calls:
            c.cancel()
    for w in workers:
        w.join(timeout=30)
    time.sleep(1.0)
    print(f"watch: server threads {proc_status(pid, 'Threads')} after the streams ended")


def probe_uploads(stub, md, pid, n, mb, faults):
    steps = int(mb * (1 << 20) / 12)  # about 12 bytes a finite step on the wire
    tally, ids, lock = collections.Counter(), set(), threading.Lock()
    start = threading.Barrier(n)

    def upload(i):
        start.wait()
        try:
            info = stub.UploadDataset(upload_requests(f"u{i}", steps + i), metadata=md, timeout=600)
            with lock:
                tally["OK"] += 1
                ids.add(info.dataset.dataset_id if info.HasField("dataset") else str(info))
        except grpc.RpcError as e:
            with lock:
                tally[e.code().name] += 1

    workers = [threading.Thread(target=upload, args=(i,)) for i in range(n)]
    t0 = time.time()
    for w in workers:
        w.start()
    for w in workers:
        w.join()
    listed = stub.ListDatasets(pb.ListDatasetsRequest(page_size=1000), metadata=md, timeout=60)
    print(f"uploads: {n} concurrent uploads of {mb} MB ({steps} steps) in {time.time() - t0:.1f} s: "
          + ", ".join(f"{k} {v}" for k, v in sorted(tally.items()))
          + f"; {len(ids)} distinct ids accepted, {len(listed.datasets)} datasets listed; "
          + f"server peak RSS {int(proc_status(pid, 'VmHWM')) // 1024} MiB")
    for k in tally:
        if k not in ("OK", "RESOURCE_EXHAUSTED"):
            faults.append(f"uploads: {tally[k]} uploads ended {k}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("address")
    ap.add_argument("pid", type=int)
    ap.add_argument("token_a")
    ap.add_argument("token_b")
    ap.add_argument("--streams", type=int, default=600)
    ap.add_argument("--uploads", type=int, default=64)
    ap.add_argument("--upload-mb", type=float, default=9)
    args = ap.parse_args()
    channel = grpc.insecure_channel(args.address, options=[
        ("grpc.max_send_message_length", 64 << 20), ("grpc.max_receive_message_length", 64 << 20)])
    stub = rpc.CrIrlStub(channel)
    md_a = [("authorization", "Bearer " + args.token_a)]
    faults = []
    info = stub.UploadDataset(upload_requests("seed", 400), metadata=md_a, timeout=60)
    dataset_id = info.dataset.dataset_id
    # A job that stays QUEUED while the watchers look (a WatchJob stream of a
    # finished job ends at once): the server runs one worker, busy with a
    # continuous job on 1e6 samples submitted first.
    big = stub.UploadDataset(continuous_requests(1000000), metadata=md_a, timeout=300)
    blocker = stub.SubmitJob(pb.SubmitJobRequest(spec=pb.JobSpec(
        dataset_id=big.dataset.dataset_id, gaussian_linear=pb.GaussianLinearPolicySpec())),
        metadata=md_a, timeout=30)
    job = stub.SubmitJob(pb.SubmitJobRequest(spec=pb.JobSpec(dataset_id=dataset_id)),
                         metadata=md_a, timeout=30)
    job_id = job.job_id
    probe_tokens(stub, args.token_a, job_id, dataset_id, faults)
    probe_watch(stub, md_a, job_id, args.pid, args.streams, faults)
    probe_uploads(stub, md_a, args.pid, args.uploads, args.upload_mb, faults)
    for j in (job_id, blocker.job_id):
        code_of(lambda: stub.CancelJob(pb.CancelJobRequest(job_id=j), metadata=md_a, timeout=30))
    try:
        os.kill(args.pid, 0)
        print("server: alive after the probes")
    except OSError:
        faults.append("server: died during the probes")
    for f in faults:
        print("FAULT", f)
    sys.exit(1 if faults else 0)


if __name__ == "__main__":
    main()

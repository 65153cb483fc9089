"""A numpy-friendly client of crirl_server (wire API crirl.v1, docs/api.md).

Calls return small dataclasses (Job, DatasetInfo, JobEvent, Result) with
string states ("QUEUED", "RUNNING", "SUCCEEDED", "FAILED", "CANCELLED");
failed calls raise the crirl.errors class of their gRPC code (NotFound is a
LookupError, InvalidArgument a ValueError naming the field, ...)."""
from __future__ import annotations

import functools
import json
import os
import uuid
from dataclasses import dataclass
from typing import Callable, Dict, Iterator, List, Optional, Sequence, Union

import grpc
import numpy as np

from crirl import errors, formats
from crirl.messages import (CRITERIA, ECO_R_MODES, FINISHED, JOB_STATES, SOLVERS, DatasetInfo, Job, JobEvent,
                            Result, state_name)
from crirl.v1 import crirl_pb2 as pb
from crirl.v1 import crirl_pb2_grpc as pb_grpc


def _choice(field_name: str, value: str, table: Dict[str, int]) -> int:
    """table[value], or ValueError naming the field and the valid values."""
    if value not in table:
        raise ValueError(f"{field_name}: {value!r} is not one of {', '.join(table)}")
    return table[value]


class _BearerToken(grpc.UnaryUnaryClientInterceptor, grpc.UnaryStreamClientInterceptor,
                   grpc.StreamUnaryClientInterceptor, grpc.StreamStreamClientInterceptor):
    """Adds "authorization: Bearer TOKEN" to every call (plaintext or TLS
    channels alike, as the C++ client does)."""

    def __init__(self, token: str):
        self._metadata = ("authorization", "Bearer " + token)

    def _details(self, details):
        metadata = list(details.metadata or []) + [self._metadata]
        fields = {f: getattr(details, f, None) for f in
                  ("method", "timeout", "credentials", "wait_for_ready", "compression")}
        return _CallDetails(metadata=metadata, **fields)

    def intercept_unary_unary(self, continuation, details, request):
        return continuation(self._details(details), request)

    def intercept_unary_stream(self, continuation, details, request):
        return continuation(self._details(details), request)

    def intercept_stream_unary(self, continuation, details, requests):
        return continuation(self._details(details), requests)

    def intercept_stream_stream(self, continuation, details, requests):
        return continuation(self._details(details), requests)


@dataclass
class _CallDetails(grpc.ClientCallDetails):
    method: str
    timeout: Optional[float]
    metadata: Optional[list]
    credentials: Optional[grpc.CallCredentials]
    wait_for_ready: Optional[bool]
    compression: Optional[grpc.Compression]


def _read(path: Optional[str]) -> Optional[bytes]:
    if not path:
        return None
    with open(path, "rb") as f:
        return f.read()


def _rpc(method):
    """Decorator: a grpc.RpcError escaping `method` becomes its
    crirl.errors class."""
    @functools.wraps(method)
    def wrapper(*args, **kwargs):
        try:
            return method(*args, **kwargs)
        except errors.CrirlError:
            raise
        except grpc.RpcError as e:
            raise errors.from_rpc_error(e) from None
    return wrapper


class Client:
    """client = Client("localhost:50051"); ds = client.upload(formats.read("d.h5"))

    `timeout` is each unary call's deadline in seconds (None = none); the
    streams of watch() have no deadline unless given one. A server with
    --auth-tokens-file needs `token` (default: $CRIRL_TOKEN); one with
    --tls-cert needs `tls=True` (system CAs) or `tls_ca` (a PEM file), and
    for mutual TLS `tls_cert` / `tls_key`. Another tenant's ids are
    NOT_FOUND (crirl.errors.NotFound, a LookupError)."""

    def __init__(self, address: str = "localhost:50051", timeout: Optional[float] = 60.0,
                 channel: Optional[grpc.Channel] = None, *, token: Optional[str] = None,
                 tls: bool = False, tls_ca: Optional[str] = None,
                 tls_cert: Optional[str] = None, tls_key: Optional[str] = None):
        self.timeout = timeout
        if channel is None:
            if tls or tls_ca or tls_cert:
                if bool(tls_cert) != bool(tls_key):
                    raise ValueError("tls_cert and tls_key: give both or neither")
                creds = grpc.ssl_channel_credentials(root_certificates=_read(tls_ca),
                                                     private_key=_read(tls_key),
                                                     certificate_chain=_read(tls_cert))
                channel = grpc.secure_channel(address, creds)
            else:
                channel = grpc.insecure_channel(address)
        self._raw_channel = channel
        token = token if token is not None else os.environ.get("CRIRL_TOKEN", "")
        self.channel = grpc.intercept_channel(channel, _BearerToken(token)) if token else channel
        self.stub = pb_grpc.CrIrlStub(self.channel)

    def close(self):
        """Closes the channel."""
        self._raw_channel.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def wait_ready(self, timeout: Optional[float] = None):
        """Blocks until the channel is connected; crirl.errors.Unavailable
        after `timeout` seconds (default: the client's timeout)."""
        try:
            grpc.channel_ready_future(self._raw_channel).result(timeout=timeout or self.timeout)
        except grpc.FutureTimeoutError:
            raise errors.Unavailable(grpc.StatusCode.UNAVAILABLE,
                                     "the server did not answer (is crirl_server running? TLS settings?)") from None

    # ------------------------------------------------------------ datasets
    @_rpc
    def upload(self, data: Union[formats.Dataset, str], *, gamma: Optional[float] = None,
               features: Union[None, str, np.ndarray] = None, absorbing_state: Optional[int] = None,
               num_states: int = 0, num_actions: int = 0, horizon: int = 0,
               metadata: Optional[Dict[str, str]] = None, chunk_steps: int = 4096,
               **read_options) -> DatasetInfo:
        """Uploads a Dataset, or a file path read with formats.read
        (read_options: format=, columns=). Finite data need num_states /
        num_actions (from the arguments, the file, or max id + 1, as the
        CLI). features: the policy's state features, a (num_states x F)
        array or a `state,f0,...` CSV path (formats.read_features; default
        one-hot). horizon 0 = the longest episode, as `crirl upload`, so the
        same data get the same dataset id from both clients. A file declaring
        Discrete(N) states takes num_states=N + 1 with absorbing_state=N (the
        state crirl adds: gymnasium's Taxi-v3 as crirl's 501-state Taxi)."""
        if isinstance(data, str):
            data = formats.read(data, num_states=num_states, num_actions=num_actions,
                                absorbing_state=-1 if absorbing_state is None else absorbing_state, **read_options)
        if horizon == 0:
            horizon = max(len(a) for a in data.actions)
        header = pb.DatasetHeader(gamma=gamma or data.gamma, horizon=horizon, metadata=metadata or {})
        if data.finite:
            ns = num_states or data.num_states or int(max(s.max() for s in data.states)) + 1
            na = num_actions or data.num_actions or int(max(a.max() for a in data.actions)) + 1
            domain = pb.FiniteDomain(num_states=ns, num_actions=na)
            if features is not None:
                if isinstance(features, (str, os.PathLike)):
                    features = formats.read_features(os.fspath(features), ns)
                domain.state_features.extend(pb.FeatureRow(values=row) for row in np.asarray(features, float))
            if absorbing_state is not None and absorbing_state >= 0:
                domain.absorbing_state = absorbing_state
            header.finite.CopyFrom(domain)
        else:
            if features is not None or absorbing_state is not None:
                raise ValueError("features, absorbing_state: finite data only; this dataset is continuous")
            header.continuous.CopyFrom(pb.ContinuousDomain(state_dim=data.states[0].shape[1],
                                                           action_dim=data.actions[0].shape[1]))
        r = self.stub.UploadDataset(self._upload_requests(header, data, chunk_steps), timeout=self.timeout)
        return DatasetInfo.from_proto(r.dataset, created=r.created)

    def upload_arrays(self, states, actions, episode_lengths=None, episode_ids=None, rewards=None,
                      terminated=None, **kwargs) -> DatasetInfo:
        """Uploads flat per-step arrays (see formats.Dataset.from_arrays);
        kwargs are upload's."""
        data = formats.Dataset.from_arrays(states, actions, episode_lengths=episode_lengths,
                                           episode_ids=episode_ids, rewards=rewards, terminated=terminated)
        return self.upload(data, **kwargs)

    @staticmethod
    def _upload_requests(header, data, chunk_steps) -> Iterator[pb.UploadDatasetRequest]:
        yield pb.UploadDatasetRequest(header=header)
        chunk = pb.StepChunk()
        n = 0
        for e, (s, a) in enumerate(zip(data.states, data.actions)):
            r = data.rewards[e] if data.rewards is not None else None
            last = len(a) - 1
            for t in range(len(a)):
                done = bool(data.terminated[e]) and t == last
                if data.finite:
                    step = pb.FiniteStep(episode=e, t=t, state=int(s[t]), action=int(a[t]), done=done)
                    if r is not None:
                        step.reward = float(r[t])
                    chunk.finite_steps.append(step)
                else:
                    step = pb.ContinuousStep(episode=e, t=t, state=s[t].tolist(), action=a[t].tolist(), done=done)
                    if r is not None:
                        step.reward = float(r[t])
                    chunk.continuous_steps.append(step)
                n += 1
                if n == chunk_steps:
                    yield pb.UploadDatasetRequest(chunk=chunk)
                    chunk, n = pb.StepChunk(), 0
        if n:
            yield pb.UploadDatasetRequest(chunk=chunk)

    @_rpc
    def dataset(self, dataset_id: str) -> DatasetInfo:
        """The stored dataset's description; NotFound if there is none."""
        return DatasetInfo.from_proto(self.stub.GetDataset(pb.GetDatasetRequest(dataset_id=dataset_id),
                                                           timeout=self.timeout))

    @_rpc
    def datasets(self) -> List[DatasetInfo]:
        """Every stored dataset of the caller's tenant (all pages)."""
        out, token = [], ""
        while True:
            r = self.stub.ListDatasets(pb.ListDatasetsRequest(page_size=1000, page_token=token), timeout=self.timeout)
            out.extend(DatasetInfo.from_proto(d) for d in r.datasets)
            token = r.next_page_token
            if not token:
                return out

    @_rpc
    def delete_dataset(self, dataset_id: str):
        """Deletes a dataset; FailedPrecondition while queued or running
        jobs use it."""
        self.stub.DeleteDataset(pb.DeleteDatasetRequest(dataset_id=dataset_id), timeout=self.timeout)

    # ------------------------------------------------------------ jobs
    @_rpc
    def submit(self, dataset_id: str, *, eps: Optional[float] = None, sigma: Optional[Sequence[float]] = None,
               diagonal: bool = False, criterion: str = "tr-proj", solver: str = "auto",
               eco_r: str = "model-free", theta: Optional[Sequence[float]] = None, bc_l2: Optional[float] = None,
               eco_q_tolerance: float = 0.0, eco_r_tolerance: float = 0.0,
               definiteness_ratio: Optional[float] = None, penalty: Optional[float] = None,
               knn: Optional[Dict] = None, seed: int = 0, labels: Optional[Dict[str, str]] = None,
               request_id: Optional[str] = None, rbf: Optional[Dict] = None,
               sdp_epsilon: Optional[float] = None, bootstrap: Optional[int] = None,
               bootstrap_level: Optional[float] = None) -> Job:
        """Queues a CR-IRL job and returns it (QUEUED). eps for a finite
        Boltzmann policy, sigma (one per action component) for a continuous
        linear Gaussian one; rbf (keys of GaussianRbfPolicySpec:
        centres_per_dim, width, sigma, bias) for the continuous Gaussian RBF
        policy of thesis eq. (5.8); knn keys are those of KnnRewardSpec
        (neighbors, state_bandwidth, action_bandwidth, penalize, alpha,
        penalty_neighbors, penalty_bandwidth). criterion: tr-proj | tr-heu |
        tr-opt | me-opt; solver: auto | reduced | dense; eco_r: model-free |
        model-based (ValueError listing them otherwise). The tolerances are
        ECO-Q's and ECO-R's relative rank tolerances (0 = server default).
        bootstrap (>= 2 replicates) and bootstrap_level (in (0, 1), default
        0.9): episode bootstrap intervals, drawn with `seed` (Result.lower,
        Result.upper)."""
        spec = pb.JobSpec(dataset_id=dataset_id, criterion=_choice("criterion", criterion, CRITERIA),
                          solver=_choice("solver", solver, SOLVERS),
                          eco_r_mode=_choice("eco_r", eco_r, ECO_R_MODES), eco_q_tolerance=eco_q_tolerance,
                          eco_r_tolerance=eco_r_tolerance, seed=seed, labels=labels or {})
        if rbf is not None:
            if sigma is not None or diagonal:
                raise ValueError("rbf: give the RBF policy's sigma inside rbf; diagonal is linear-only")
            spec.gaussian_rbf.CopyFrom(_message(pb.GaussianRbfPolicySpec, "rbf", rbf))
        elif sigma is not None:
            spec.gaussian_linear.CopyFrom(pb.GaussianLinearPolicySpec(sigma=list(sigma), diagonal=diagonal))
        else:
            spec.boltzmann.CopyFrom(pb.BoltzmannPolicySpec(eps=eps or 0.0))
        if theta is not None:
            spec.theta.extend(np.asarray(theta, float).ravel().tolist())
        # The optional fields are set only when given (unset: the server's default).
        for field, value in (("bc_l2", bc_l2), ("definiteness_ratio", definiteness_ratio),
                             ("unvisited_penalty", penalty), ("sdp_epsilon", sdp_epsilon),
                             ("bootstrap_replicates", bootstrap), ("bootstrap_level", bootstrap_level)):
            if value is not None:
                setattr(spec, field, value)
        if knn:
            spec.knn.CopyFrom(_message(pb.KnnRewardSpec, "knn", knn))
        return Job.from_proto(self.stub.SubmitJob(
            pb.SubmitJobRequest(spec=spec, request_id=request_id or uuid.uuid4().hex), timeout=self.timeout))

    @_rpc
    def job(self, job_id: str) -> Job:
        """The job's current state; NotFound if there is none."""
        return Job.from_proto(self.stub.GetJob(pb.GetJobRequest(job_id=job_id), timeout=self.timeout))

    @_rpc
    def jobs(self, state: Union[str, int, None] = None, dataset_id: str = "") -> List[Job]:
        """Every job (all pages), or those in `state` (one of JOB_STATES)
        and of `dataset_id`."""
        if state is None or state == "":
            wire_state = pb.JOB_STATE_UNSPECIFIED
        elif isinstance(state, str):
            wire_state = _choice("state", state, {s: pb.JobState.Value("JOB_STATE_" + s) for s in JOB_STATES})
        else:
            wire_state = state
        out, token = [], ""
        while True:
            r = self.stub.ListJobs(pb.ListJobsRequest(page_size=1000, page_token=token, state=wire_state,
                                                      dataset_id=dataset_id), timeout=self.timeout)
            out.extend(Job.from_proto(j) for j in r.jobs)
            token = r.next_page_token
            if not token:
                return out

    @_rpc
    def cancel(self, job_id: str) -> Job:
        """Asks a queued or running job to stop; returns the job."""
        return Job.from_proto(self.stub.CancelJob(pb.CancelJobRequest(job_id=job_id), timeout=self.timeout))

    @_rpc
    def delete_job(self, job_id: str):
        """Deletes a finished job and its result."""
        self.stub.DeleteJob(pb.DeleteJobRequest(job_id=job_id), timeout=self.timeout)

    @_rpc
    def watch(self, job_id: str, callback: Optional[Callable[[JobEvent], None]] = None,
              timeout: Optional[float] = None, *, raise_on_failure: bool = False) -> Job:
        """Streams the job's events to callback(event) until it finishes and
        returns the final Job. No deadline unless `timeout` (seconds) is
        given: a long job is watched to its end (DeadlineExceeded, a
        TimeoutError, when the timeout passes; the job goes on). With
        raise_on_failure, a FAILED or CANCELLED job raises
        crirl.errors.JobFailed (its .job is the final Job)."""
        for event in self.stub.WatchJob(pb.WatchJobRequest(job_id=job_id), timeout=timeout):
            if callback is not None:
                callback(JobEvent.from_proto(event))
        final = self.job(job_id)
        if raise_on_failure and final.state in ("FAILED", "CANCELLED"):
            raise errors.JobFailed(final)
        return final

    def run(self, data: Union[formats.Dataset, str], *, callback: Optional[Callable[[JobEvent], None]] = None,
            gamma: Optional[float] = None, features: Union[None, str, np.ndarray] = None,
            absorbing_state: Optional[int] = None, num_states: int = 0, num_actions: int = 0,
            horizon: int = 0, metadata: Optional[Dict[str, str]] = None, read_options: Optional[Dict] = None,
            **spec) -> Result:
        """Upload, submit, watch and download in one call, like `crirl run`:
        `data` and the upload keywords as upload(), `spec` the keywords of
        submit() (eps=, sigma=, criterion=, knn=, ...). Returns the Result;
        raises crirl.errors.JobFailed if the job fails."""
        info = self.upload(data, gamma=gamma, features=features, absorbing_state=absorbing_state,
                           num_states=num_states, num_actions=num_actions, horizon=horizon, metadata=metadata,
                           **(read_options or {}))
        job = self.submit(info.dataset_id, **spec)
        self.watch(job.job_id, callback=callback, raise_on_failure=True)
        return self.result(job.job_id)

    # ------------------------------------------------------------ results
    @_rpc
    def result(self, job_id: str) -> Result:
        """The succeeded job's result (FailedPrecondition before it
        finishes). Finite results carry the full reward table."""
        header, rows = None, {}
        for chunk in self.stub.GetResult(pb.GetResultRequest(job_id=job_id), timeout=self.timeout):
            if chunk.HasField("header"):
                header = chunk.header
            else:
                for i, row in enumerate(chunk.table_rows.rows):
                    rows[chunk.table_rows.first_state + i] = list(row.values)
        d = header.diagnostics
        res = Result(job_id=job_id, theta=np.array(header.theta),
                     diagnostics=json.loads(d.summary_json) if d.summary_json else {},
                     singular_values=np.array(d.singular_values), hessian_eigenvalues=np.array(d.hessian_eigenvalues))
        if d.HasField("holdout"):
            h = d.holdout
            res.holdout = {f.name: getattr(h, f.name) for f in h.DESCRIPTOR.fields}
            for name in ("in_sample_gradient", "heldout_gradient", "in_sample_hessian_eigenvalues",
                         "heldout_hessian_eigenvalues", "heldout_step"):
                res.holdout[name] = np.array(res.holdout[name], dtype=float)
        if header.HasField("continuous_model") and header.continuous_model.state_dim > 0:
            m = header.continuous_model
            res.support_states = np.array(m.support_states).reshape(-1, m.state_dim)
            res.support_actions = np.array(m.support_actions).reshape(-1, m.action_dim)
            res.values = np.array(m.values)
            res.knn = {f.name: v for f, v in m.knn.ListFields()}
            # Issue 23: the rewards of transitions that end an episode
            # (docs/file-formats.md "Absorbing state"); None when the data
            # had no terminated episode or the result predates them.
            res.terminal = ({f.name: v for f, v in m.terminal.ListFields()}
                            if m.HasField("terminal") else None)
        else:
            res.reward_table = np.array([rows[s] for s in range(header.num_states)]) if rows else None
            res.visited = np.array([[v.state, v.action, v.reward] for v in header.visited_rewards])
        if header.HasField("bootstrap"):
            # Issue 25: one interval per row of `visited` (finite) or per
            # support point (continuous); NaN where no replicate visited it.
            b = header.bootstrap
            if b.pairs:
                res.lower = np.array([p.lower for p in b.pairs])
                res.upper = np.array([p.upper for p in b.pairs])
                res.visited_fraction = np.array([p.visited for p in b.pairs])
            else:
                res.lower, res.upper = np.array(b.lower), np.array(b.upper)
                res.visited_fraction = np.array(b.visited)
            res.bootstrap = {"replicates": b.replicates, "level": b.level, "seed": b.seed,
                             "failed_replicates": b.failed_replicates,
                             "stable_sign_fraction": b.stable_sign_fraction}
        return res

    @_rpc
    def evaluate(self, job_id: str, states, actions, ends=None, intervals: bool = False):
        """The job's reward at query points, on the server: integer arrays
        (finite) or (n x d), (n x m) real arrays (continuous). For many
        queries, Result.reward_model() evaluates locally.

        ends (continuous only, optional): how each transition ends, one per
        point, as the points CSV's done column: 0 continues, 1 enters the
        absorbing state, 2 another terminal state; the model's terminal
        rewards (Result.terminal) then apply. None = every transition
        continues. The server checks the values (ValueError naming
        query_ends).

        intervals=True returns (rewards, lower, upper), the bootstrap
        interval of each query (ValueError when the job has none)."""
        states, actions = np.asarray(states), np.asarray(actions)
        req = pb.EvaluateRewardRequest(job_id=job_id)
        if states.ndim == 1 and np.issubdtype(states.dtype, np.integer):
            req.states.extend(states.tolist())
            req.actions.extend(actions.tolist())
        else:
            req.query_states.extend(np.asarray(states, float).reshape(len(states), -1).ravel().tolist())
            req.query_actions.extend(np.asarray(actions, float).reshape(len(actions), -1).ravel().tolist())
        if ends is not None:
            e = np.asarray(ends)
            if e.ndim != 1 or (e.size and not np.issubdtype(e.dtype, np.integer)):
                raise ValueError("ends: expected a 1-D array of integers 0, 1 or 2")
            req.query_ends.extend(int(v) for v in e)
        response = self.stub.EvaluateReward(req, timeout=self.timeout)
        if not intervals:
            return np.array(response.rewards)
        if len(response.lower) != len(response.rewards):
            raise ValueError(f"intervals: job {job_id} has no bootstrap intervals (submit with bootstrap=N)")
        return np.array(response.rewards), np.array(response.lower), np.array(response.upper)


def _message(cls, name: str, values: Dict):
    """cls(**values), or ValueError naming the unknown keys and the valid ones."""
    known = [f.name for f in cls.DESCRIPTOR.fields]
    unknown = sorted(set(values) - set(known))
    if unknown:
        raise ValueError(f"{name}: unknown key(s) {', '.join(unknown)}; valid: {', '.join(known)}")
    return cls(**values)


# The dataclasses lived here before crirl.messages; kept importable from here.
__all__ = ["Client", "DatasetInfo", "FINISHED", "JOB_STATES", "Job", "JobEvent", "Result", "state_name"]

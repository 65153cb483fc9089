"""A thin, numpy-friendly client of crirl_server (wire API crirl.v1,
docs/api.md). Errors are grpc.RpcError with the server's code and message
(INVALID_ARGUMENT names the field)."""
from __future__ import annotations

import json
import os
import uuid
from dataclasses import dataclass, field
from typing import Callable, Dict, Iterator, List, Optional, Sequence, Union

import grpc
import numpy as np

from crirl import formats
from crirl.v1 import crirl_pb2 as pb
from crirl.v1 import crirl_pb2_grpc as pb_grpc

_CRITERIA = {"tr-proj": pb.CRITERION_TR_PROJ, "tr-heu": pb.CRITERION_TR_HEU,
             "tr-opt": pb.CRITERION_TR_OPT, "me-opt": pb.CRITERION_ME_OPT}
_SOLVERS = {"auto": pb.SOLVER_PATH_AUTO, "reduced": pb.SOLVER_PATH_REDUCED, "dense": pb.SOLVER_PATH_DENSE}
_ECO_R = {"model-free": pb.ECO_R_MODE_MODEL_FREE, "model-based": pb.ECO_R_MODE_MODEL_BASED}
FINISHED = (pb.JOB_STATE_SUCCEEDED, pb.JOB_STATE_FAILED, pb.JOB_STATE_CANCELLED)


def state_name(state: int) -> str:
    """"SUCCEEDED" for pb.JOB_STATE_SUCCEEDED, etc."""
    return pb.JobState.Name(state).replace("JOB_STATE_", "")


@dataclass
class Result:
    """A finished job's result. Finite: reward_table (num_states x
    num_actions), visited (n x 3: state, action, reward). Continuous: the kNN
    reward model's support_states (n x d), support_actions (n x m) and
    values (n)."""

    job_id: str
    theta: np.ndarray
    diagnostics: Dict
    singular_values: np.ndarray
    hessian_eigenvalues: np.ndarray
    reward_table: Optional[np.ndarray] = None
    visited: Optional[np.ndarray] = None
    support_states: Optional[np.ndarray] = None
    support_actions: Optional[np.ndarray] = None
    values: Optional[np.ndarray] = None
    knn: Dict = field(default_factory=dict)
    terminal: Optional[Dict] = None  # ContinuousRewardModel.terminal fields, or None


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


class Client:
    """client = Client("localhost:50051"); ds = client.upload(formats.read("d.h5"))

    A server with --auth-tokens-file needs `token` (default: $CRIRL_TOKEN);
    one with --tls-cert needs `tls=True` (system CAs) or `tls_ca` (a PEM
    file), and for mutual TLS `tls_cert` / `tls_key`. Another tenant's ids
    are NOT_FOUND."""

    def __init__(self, address: str = "localhost:50051", timeout: float = 60.0,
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
        self._raw_channel.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def wait_ready(self, timeout: Optional[float] = None):
        grpc.channel_ready_future(self._raw_channel).result(timeout=timeout or self.timeout)

    # ------------------------------------------------------------ datasets
    def upload(self, data: Union[formats.Dataset, str], *, gamma: Optional[float] = None,
               features: Optional[np.ndarray] = None, absorbing_state: Optional[int] = None,
               num_states: int = 0, num_actions: int = 0, horizon: int = 0,
               metadata: Optional[Dict[str, str]] = None, chunk_steps: int = 4096,
               **read_options) -> pb.DatasetInfo:
        """Uploads a Dataset, or a file path read with formats.read
        (read_options: format=, columns=). Finite data need num_states /
        num_actions (from the data, the file or the arguments)."""
        if isinstance(data, str):
            data = formats.read(data, num_states=num_states, num_actions=num_actions, **read_options)
        header = pb.DatasetHeader(gamma=gamma or data.gamma, horizon=horizon, metadata=metadata or {})
        if data.finite:
            ns = num_states or data.num_states or int(max(s.max() for s in data.states)) + 1
            na = num_actions or data.num_actions or int(max(a.max() for a in data.actions)) + 1
            domain = pb.FiniteDomain(num_states=ns, num_actions=na)
            if features is not None:
                domain.state_features.extend(pb.FeatureRow(values=row) for row in np.asarray(features, float))
            if absorbing_state is not None:
                domain.absorbing_state = absorbing_state
            header.finite.CopyFrom(domain)
        else:
            header.continuous.CopyFrom(pb.ContinuousDomain(state_dim=data.states[0].shape[1],
                                                           action_dim=data.actions[0].shape[1]))
        return self.stub.UploadDataset(self._upload_requests(header, data, chunk_steps),
                                       timeout=self.timeout).dataset

    def upload_arrays(self, states, actions, episode_lengths=None, episode_ids=None, rewards=None,
                      terminated=None, **kwargs) -> pb.DatasetInfo:
        """Uploads flat per-step arrays (see formats.Dataset.from_arrays)."""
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

    def datasets(self) -> List[pb.DatasetInfo]:
        out, token = [], ""
        while True:
            r = self.stub.ListDatasets(pb.ListDatasetsRequest(page_size=1000, page_token=token), timeout=self.timeout)
            out.extend(r.datasets)
            token = r.next_page_token
            if not token:
                return out

    def delete_dataset(self, dataset_id: str):
        self.stub.DeleteDataset(pb.DeleteDatasetRequest(dataset_id=dataset_id), timeout=self.timeout)

    # ------------------------------------------------------------ jobs
    def submit(self, dataset_id: str, *, eps: Optional[float] = None, sigma: Optional[Sequence[float]] = None,
               diagonal: bool = False, criterion: str = "tr-proj", solver: str = "auto",
               eco_r: str = "model-free", theta: Optional[Sequence[float]] = None, bc_l2: Optional[float] = None,
               eco_q_tolerance: float = 0.0, eco_r_tolerance: float = 0.0,
               definiteness_ratio: Optional[float] = None, penalty: Optional[float] = None,
               knn: Optional[Dict] = None, seed: int = 0, labels: Optional[Dict[str, str]] = None,
               request_id: Optional[str] = None, rbf: Optional[Dict] = None) -> pb.Job:
        """Queues a CR-IRL job: eps for a finite Boltzmann policy, sigma (one
        per action component) for a continuous linear Gaussian one; rbf (keys
        of GaussianRbfPolicySpec: centres_per_dim, width, sigma, bias) for the
        continuous Gaussian RBF policy of thesis eq. (5.8); knn keys are those
        of KnnRewardSpec (neighbors, state_bandwidth, penalize, alpha, ...)."""
        spec = pb.JobSpec(dataset_id=dataset_id, criterion=_CRITERIA[criterion], solver=_SOLVERS[solver],
                          eco_r_mode=_ECO_R[eco_r], eco_q_tolerance=eco_q_tolerance,
                          eco_r_tolerance=eco_r_tolerance, seed=seed, labels=labels or {})
        if rbf is not None:
            if sigma is not None or diagonal:
                raise ValueError("rbf: give the RBF policy's sigma inside rbf; diagonal is linear-only")
            spec.gaussian_rbf.CopyFrom(pb.GaussianRbfPolicySpec(**rbf))
        elif sigma is not None:
            spec.gaussian_linear.CopyFrom(pb.GaussianLinearPolicySpec(sigma=list(sigma), diagonal=diagonal))
        else:
            spec.boltzmann.CopyFrom(pb.BoltzmannPolicySpec(eps=eps or 0.0))
        if theta is not None:
            spec.theta.extend(np.asarray(theta, float).ravel().tolist())
        if bc_l2 is not None:
            spec.bc_l2 = bc_l2
        if definiteness_ratio is not None:
            spec.definiteness_ratio = definiteness_ratio
        if penalty is not None:
            spec.unvisited_penalty = penalty
        if knn:
            spec.knn.CopyFrom(pb.KnnRewardSpec(**knn))
        return self.stub.SubmitJob(pb.SubmitJobRequest(spec=spec, request_id=request_id or uuid.uuid4().hex),
                                   timeout=self.timeout)

    def job(self, job_id: str) -> pb.Job:
        return self.stub.GetJob(pb.GetJobRequest(job_id=job_id), timeout=self.timeout)

    def jobs(self, state: int = pb.JOB_STATE_UNSPECIFIED, dataset_id: str = "") -> List[pb.Job]:
        out, token = [], ""
        while True:
            r = self.stub.ListJobs(pb.ListJobsRequest(page_size=1000, page_token=token, state=state,
                                                      dataset_id=dataset_id), timeout=self.timeout)
            out.extend(r.jobs)
            token = r.next_page_token
            if not token:
                return out

    def cancel(self, job_id: str) -> pb.Job:
        return self.stub.CancelJob(pb.CancelJobRequest(job_id=job_id), timeout=self.timeout)

    def delete_job(self, job_id: str):
        self.stub.DeleteJob(pb.DeleteJobRequest(job_id=job_id), timeout=self.timeout)

    def watch(self, job_id: str, callback: Optional[Callable[[pb.JobEvent], None]] = None,
              timeout: Optional[float] = None) -> pb.Job:
        """Streams the job's events to callback(event) until it finishes;
        returns the final Job."""
        for event in self.stub.WatchJob(pb.WatchJobRequest(job_id=job_id), timeout=timeout or self.timeout):
            if callback is not None:
                callback(event)
        return self.job(job_id)

    # ------------------------------------------------------------ results
    def result(self, job_id: str) -> Result:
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
        return res

    def evaluate(self, job_id: str, states, actions) -> np.ndarray:
        """The job's reward at query points: integer arrays (finite) or
        (n x d), (n x m) real arrays (continuous)."""
        states, actions = np.asarray(states), np.asarray(actions)
        req = pb.EvaluateRewardRequest(job_id=job_id)
        if states.ndim == 1 and np.issubdtype(states.dtype, np.integer):
            req.states.extend(states.tolist())
            req.actions.extend(actions.tolist())
        else:
            req.query_states.extend(np.asarray(states, float).reshape(len(states), -1).ravel().tolist())
            req.query_actions.extend(np.asarray(actions, float).reshape(len(actions), -1).ravel().tolist())
        return np.array(self.stub.EvaluateReward(req, timeout=self.timeout).rewards)

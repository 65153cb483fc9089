"""The values crirl.Client returns: Job, JobEvent, DatasetInfo and Result
as small dataclasses with string states, built from the wire messages
(crirl.v1), and the names of the wire enums' values."""
from __future__ import annotations

import datetime
import json
from dataclasses import dataclass, field
from typing import Dict, Optional, Union

import grpc
import numpy as np

from crirl.reward_model import KnnRewardModel, RewardModel, TableRewardModel
from crirl.v1 import crirl_pb2 as pb


CRITERIA = {"tr-proj": pb.CRITERION_TR_PROJ, "tr-heu": pb.CRITERION_TR_HEU,
            "tr-opt": pb.CRITERION_TR_OPT, "me-opt": pb.CRITERION_ME_OPT}


SOLVERS = {"auto": pb.SOLVER_PATH_AUTO, "reduced": pb.SOLVER_PATH_REDUCED, "dense": pb.SOLVER_PATH_DENSE}


ECO_R_MODES = {"model-free": pb.ECO_R_MODE_MODEL_FREE, "model-based": pb.ECO_R_MODE_MODEL_BASED}


JOB_STATES = ("QUEUED", "RUNNING", "SUCCEEDED", "FAILED", "CANCELLED")


FINISHED = ("SUCCEEDED", "FAILED", "CANCELLED")


def state_name(state: Union[int, str]) -> str:
    """"SUCCEEDED" for pb.JOB_STATE_SUCCEEDED (or for "SUCCEEDED")."""
    if isinstance(state, str):
        return state
    return pb.JobState.Name(state).replace("JOB_STATE_", "")


def _time(ts) -> Optional[datetime.datetime]:
    if ts is None or (ts.seconds == 0 and ts.nanos == 0):
        return None
    return ts.ToDatetime().replace(tzinfo=datetime.timezone.utc)


@dataclass
class Job:
    """A job as the server reports it. state is one of JOB_STATES; when
    FAILED (or CANCELLED), error_code is the gRPC code name of the failure
    and error_message the server's message. proto is the wire message."""

    job_id: str
    state: str
    phase: str = ""
    progress: float = 0.0
    dataset_id: str = ""
    error_code: str = ""
    error_message: str = ""
    labels: Dict[str, str] = field(default_factory=dict)
    attempts: int = 0
    cancel_requested: bool = False
    tenant: str = ""
    request_id: str = ""
    create_time: Optional[datetime.datetime] = None
    start_time: Optional[datetime.datetime] = None
    end_time: Optional[datetime.datetime] = None
    proto: Optional[pb.Job] = field(default=None, repr=False, compare=False)

    @property
    def finished(self) -> bool:
        """True once SUCCEEDED, FAILED or CANCELLED."""
        return self.state in FINISHED

    @property
    def succeeded(self) -> bool:
        """True when SUCCEEDED."""
        return self.state == "SUCCEEDED"

    @classmethod
    def from_proto(cls, j: pb.Job) -> "Job":
        """The dataclass of a crirl.v1.Job message."""
        code = ""
        if j.error.code:
            code = next((c.name for c in grpc.StatusCode if c.value[0] == j.error.code), str(j.error.code))
        return cls(job_id=j.job_id, state=state_name(j.state), phase=j.phase, progress=j.progress,
                   dataset_id=j.spec.dataset_id, error_code=code, error_message=j.error.message,
                   labels=dict(j.spec.labels), attempts=j.attempts, cancel_requested=j.cancel_requested,
                   tenant=j.tenant, request_id=j.request_id, create_time=_time(j.create_time),
                   start_time=_time(j.start_time), end_time=_time(j.end_time), proto=j)


@dataclass
class JobEvent:
    """One event of Client.watch: sequence 1, 2, ... per job; summary is
    the phase's summary (the result summary's keys) when a phase finished."""

    job_id: str
    sequence: int
    state: str
    phase: str
    progress: float
    message: str = ""
    summary: Dict = field(default_factory=dict)
    time: Optional[datetime.datetime] = None

    @classmethod
    def from_proto(cls, e: pb.JobEvent) -> "JobEvent":
        """The dataclass of a crirl.v1.JobEvent message."""
        return cls(job_id=e.job_id, sequence=e.sequence, state=state_name(e.state), phase=e.phase,
                   progress=e.progress, message=e.message,
                   summary=json.loads(e.summary_json) if e.summary_json else {}, time=_time(e.time))


@dataclass
class DatasetInfo:
    """A stored dataset. domain is "finite" (num_states, num_actions,
    absorbing_state or None, num_features) or "continuous" (state_dim,
    action_dim). created is True when this upload stored it, False when the
    same content was already stored (uploads are content-addressed), None
    outside an upload. proto is the wire message."""

    dataset_id: str
    domain: str
    num_episodes: int
    num_steps: int
    size_bytes: int
    gamma: float
    horizon: int = 0
    num_states: int = 0
    num_actions: int = 0
    absorbing_state: Optional[int] = None
    num_features: int = 0
    state_dim: int = 0
    action_dim: int = 0
    metadata: Dict[str, str] = field(default_factory=dict)
    tenant: str = ""
    created: Optional[bool] = None
    create_time: Optional[datetime.datetime] = None
    proto: Optional[pb.DatasetInfo] = field(default=None, repr=False, compare=False)

    @classmethod
    def from_proto(cls, d: pb.DatasetInfo, created: Optional[bool] = None) -> "DatasetInfo":
        """The dataclass of a crirl.v1.DatasetInfo message."""
        h = d.header
        info = cls(dataset_id=d.dataset_id, domain=h.WhichOneof("domain") or "", num_episodes=d.num_episodes,
                   num_steps=d.num_steps, size_bytes=d.size_bytes, gamma=h.gamma, horizon=h.horizon,
                   metadata=dict(h.metadata), tenant=d.tenant, created=created,
                   create_time=_time(d.create_time), proto=d)
        if h.HasField("finite"):
            f = h.finite
            info.num_states, info.num_actions = f.num_states, f.num_actions
            info.absorbing_state = f.absorbing_state if f.HasField("absorbing_state") else None
            info.num_features = len(f.state_features[0].values) if f.state_features else 0
        elif h.HasField("continuous"):
            info.state_dim, info.action_dim = h.continuous.state_dim, h.continuous.action_dim
        return info


@dataclass
class Result:
    """A finished job's result. Finite: reward_table (num_states x
    num_actions), visited (n x 3: state, action, reward). Continuous: the kNN
    reward model's support_states (n x d), support_actions (n x m), values
    (n) and knn (the KnnRewardSpec fields). reward_model() evaluates either
    locally."""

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
    # ContinuousRewardModel.terminal's fields (the absorbing state's rewards),
    # or None for a model without them.
    terminal: Optional[Dict] = None
    # The held-out diagnostic of a continuous result (Diagnostics.holdout,
    # issue 23), None when none ran (finite results, holdout_folds=0):
    # folds, available, in_sample_gradient / heldout_gradient (arrays),
    # in_sample_hessian_eigenvalues / heldout_hessian_eigenvalues
    # (increasing), heldout_negative_definite, heldout_step,
    # heldout_step_norm (inf unless negative definite), tolerance,
    # optimum_at_expert and the one-line verdict.
    holdout: Optional[Dict] = None
    # Bootstrap intervals (issue 25; None unless the job asked for them): one
    # per row of `visited` (finite) or per support point (continuous), NaN
    # where no replicate visited it; visited_fraction the share of the
    # replicates that did; bootstrap the replicates, level, seed,
    # failed_replicates and stable_sign_fraction.
    lower: Optional[np.ndarray] = None
    upper: Optional[np.ndarray] = None
    visited_fraction: Optional[np.ndarray] = None
    bootstrap: Optional[Dict] = None

    def reward_model(self) -> RewardModel:
        """The reward as a local crirl.RewardModel: a TableRewardModel over
        reward_table, or the KnnRewardModel of the continuous result (the
        model EvaluateReward and `crirl reward eval` evaluate)."""
        if self.support_states is not None:
            return KnnRewardModel.from_spec(self.support_states, self.support_actions, self.values, self.knn)
        if self.reward_table is None:
            raise ValueError("reward_table: this finite result has no table")
        return TableRewardModel(self.reward_table)


__all__ = ["CRITERIA", "DatasetInfo", "ECO_R_MODES", "FINISHED", "JOB_STATES", "Job", "JobEvent", "Result",
           "SOLVERS", "state_name"]

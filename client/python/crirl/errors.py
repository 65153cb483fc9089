"""Exceptions of the crirl Python client: one class per gRPC status-code
family, each also a subclass of the builtin exception a Python caller would
catch for it, so that

    try:
        client.job("no-such-job")
    except LookupError:            # crirl.errors.NotFound
        ...

works without importing grpc. Every class derives from CrirlError, which is
a grpc.RpcError with the usual code() and details() methods (code over and
over the wire; details is the server's message, which names the field at
fault for INVALID_ARGUMENT).

Code families (docs/api.md lists which call returns which code):

=====================  ==========================  ======================
gRPC code              class                        builtin
=====================  ==========================  ======================
INVALID_ARGUMENT,      InvalidArgument              ValueError
OUT_OF_RANGE
NOT_FOUND              NotFound                     LookupError
ALREADY_EXISTS         AlreadyExists                FileExistsError
UNAUTHENTICATED        Unauthenticated              PermissionError
PERMISSION_DENIED      PermissionDenied             PermissionError
FAILED_PRECONDITION,   FailedPrecondition           RuntimeError
ABORTED
RESOURCE_EXHAUSTED     ResourceExhausted            RuntimeError
UNAVAILABLE            Unavailable                  ConnectionError
DEADLINE_EXCEEDED      DeadlineExceeded             TimeoutError
CANCELLED              Cancelled                    RuntimeError
UNIMPLEMENTED          Unimplemented                NotImplementedError
INTERNAL, UNKNOWN,     Internal                     RuntimeError
DATA_LOSS
=====================  ==========================  ======================

JobFailed (a RuntimeError) is not a gRPC error: Client.watch(...,
raise_on_failure=True) and Client.run raise it when the job ends FAILED or
CANCELLED; its `job` attribute is the final crirl.Job.
"""
from __future__ import annotations

from typing import Optional

import grpc


class CrirlError(grpc.RpcError):
    """Base of every error the client raises for a failed call.

    code() is the grpc.StatusCode and details() the server's message, as on
    a grpc.RpcError; str(error) is "CODE: message"."""

    grpc_codes: tuple = ()

    def __init__(self, code: grpc.StatusCode, details: str):
        super().__init__(f"{code.name}: {details}")
        self._code = code
        self._details = details

    def code(self) -> grpc.StatusCode:
        """The gRPC status code (grpc.StatusCode)."""
        return self._code

    def details(self) -> str:
        """The server's message (names the field for INVALID_ARGUMENT)."""
        return self._details


class InvalidArgument(CrirlError, ValueError):
    """The request was refused as malformed; details() names the field."""
    grpc_codes = (grpc.StatusCode.INVALID_ARGUMENT, grpc.StatusCode.OUT_OF_RANGE)


class NotFound(CrirlError, LookupError):
    """No such dataset or job (or it belongs to another tenant)."""
    grpc_codes = (grpc.StatusCode.NOT_FOUND,)


class AlreadyExists(CrirlError, FileExistsError):
    """The object exists already."""
    grpc_codes = (grpc.StatusCode.ALREADY_EXISTS,)


class Unauthenticated(CrirlError, PermissionError):
    """No token, or one the server does not know (pass token= or set
    $CRIRL_TOKEN)."""
    grpc_codes = (grpc.StatusCode.UNAUTHENTICATED,)


class PermissionDenied(CrirlError, PermissionError):
    """The caller may not do this."""
    grpc_codes = (grpc.StatusCode.PERMISSION_DENIED,)


class FailedPrecondition(CrirlError, RuntimeError):
    """Not in this state: e.g. the result of an unfinished job, or deleting
    a dataset that queued jobs use."""
    grpc_codes = (grpc.StatusCode.FAILED_PRECONDITION, grpc.StatusCode.ABORTED)


class ResourceExhausted(CrirlError, RuntimeError):
    """Over a server limit (dataset size, queue length, memory estimate)."""
    grpc_codes = (grpc.StatusCode.RESOURCE_EXHAUSTED,)


class Unavailable(CrirlError, ConnectionError):
    """The server cannot be reached (is crirl_server running? TLS settings?)."""
    grpc_codes = (grpc.StatusCode.UNAVAILABLE,)


class DeadlineExceeded(CrirlError, TimeoutError):
    """The call's deadline passed (the job itself goes on)."""
    grpc_codes = (grpc.StatusCode.DEADLINE_EXCEEDED,)


class Cancelled(CrirlError, RuntimeError):
    """The call was cancelled."""
    grpc_codes = (grpc.StatusCode.CANCELLED,)


class Unimplemented(CrirlError, NotImplementedError):
    """The server does not implement this call."""
    grpc_codes = (grpc.StatusCode.UNIMPLEMENTED,)


class Internal(CrirlError, RuntimeError):
    """A server-side failure (INTERNAL, UNKNOWN, DATA_LOSS)."""
    grpc_codes = (grpc.StatusCode.INTERNAL, grpc.StatusCode.UNKNOWN, grpc.StatusCode.DATA_LOSS)


# A failed job's message names the JobSpec fields (the server's
# convert::ForClient maps the core's option paths onto them); these are
# submit()'s keywords for them, as the CLI's NameTheFlag names its flags.
# Only dotted paths, which no prose word matches.
SUBMIT_NAMES = {
    "spec.eco_q_tolerance": "eco_q_tolerance",
    "spec.eco_r_tolerance": "eco_r_tolerance",
    "spec.eco_r_mode": "eco_r",
    "spec.definiteness_ratio": "definiteness_ratio",
    "spec.criterion": "criterion",
    "spec.sdp_epsilon": "sdp_epsilon",
    "spec.unvisited_penalty": "penalty",
    "spec.gaussian_rbf.centres_per_dim": "rbf['centres_per_dim']",
    "spec.gaussian_rbf.width": "rbf['width']",
    "spec.knn.alpha": "knn['alpha']",
    "spec.knn.penalty_bandwidth": "knn['penalty_bandwidth']",
    "spec.knn.penalty_neighbors": "knn['penalty_neighbors']",
    "header.finite.state_features": "upload(features=)",
}


def submit_names(message: str) -> str:
    """`message` with the wire fields a failed job names replaced by the
    keywords of Client.submit ("loosen spec.eco_q_tolerance" -> "loosen
    eco_q_tolerance")."""
    for path, name in SUBMIT_NAMES.items():
        message = message.replace(path, name)
    return message


class JobFailed(RuntimeError):
    """A job ended FAILED or CANCELLED. `job` is the final crirl.Job (its
    error_message is the server's); str() is "job J FAILED: message" with
    the option paths the server names given as submit() keywords."""

    def __init__(self, job):
        message = f"job {job.job_id} {job.state}: {submit_names(job.error_message) or '(no message)'}"
        super().__init__(message)
        self.job = job


_BY_CODE = {code: cls for cls in (InvalidArgument, NotFound, AlreadyExists, Unauthenticated,
                                  PermissionDenied, FailedPrecondition, ResourceExhausted,
                                  Unavailable, DeadlineExceeded, Cancelled, Unimplemented, Internal)
            for code in cls.grpc_codes}


def error_class(code: grpc.StatusCode) -> type:
    """The CrirlError subclass for a gRPC status code (Internal for codes
    outside the table)."""
    return _BY_CODE.get(code, Internal)


def from_rpc_error(error: grpc.RpcError) -> CrirlError:
    """The CrirlError for a grpc.RpcError raised by a stub (its code() and
    details()); a CrirlError is returned unchanged."""
    if isinstance(error, CrirlError):
        return error
    code: Optional[grpc.StatusCode] = error.code() if hasattr(error, "code") else None
    details = error.details() if hasattr(error, "details") else str(error)
    code = code or grpc.StatusCode.UNKNOWN
    return error_class(code)(code, details or "")


__all__ = ["AlreadyExists", "Cancelled", "CrirlError", "DeadlineExceeded", "FailedPrecondition",
           "Internal", "InvalidArgument", "JobFailed", "NotFound", "PermissionDenied",
           "ResourceExhausted", "Unauthenticated", "Unavailable", "Unimplemented", "error_class",
           "from_rpc_error", "submit_names"]

"""Server errors as Python exceptions that keep the gRPC status code and the
field that was wrong.

    try:
        client.submit(scenario)
    except InvalidScenario as e:
        print(e.field, e.violations)   # "scenario.numerics.dx", [("scenario.numerics.dx", "...")]
"""

from __future__ import annotations

import re

import grpc


class SlidewaveError(Exception):
    """Any error the server (or the connection to it) reported.

    code: the gRPC status code name ("INVALID_ARGUMENT", "NOT_FOUND", ...)
    message: the server's text
    violations: (field, description) pairs for scenario errors, one per line
    field: the first violation's field, or None
    """

    exit_code = 3

    def __init__(self, code: str, message: str, violations: list[tuple[str, str]] | None = None):
        self.code = code
        self.message = message
        self.violations = violations or []
        self.field = self.violations[0][0] if self.violations else None
        super().__init__(f"{code}: {message}")


class InvalidScenario(SlidewaveError):
    """INVALID_ARGUMENT: the scenario (or a request field) is wrong."""

    exit_code = 2


class ResourceLimit(SlidewaveError):
    """RESOURCE_EXHAUSTED: a server limit (particles, duration, queue...)."""

    exit_code = 2


class AuthenticationError(SlidewaveError):
    """UNAUTHENTICATED: no token, or a wrong one."""

    exit_code = 4


class NotFound(SlidewaveError):
    """NOT_FOUND: no such job (or not yours)."""

    exit_code = 5


class Conflict(SlidewaveError):
    """ALREADY_EXISTS or FAILED_PRECONDITION: e.g. a request id reused for a
    different scenario, a snapshot that does not exist yet."""

    exit_code = 6


class ServerUnavailable(SlidewaveError):
    """UNAVAILABLE or DEADLINE_EXCEEDED: the server is down or shutting down."""

    exit_code = 3


class ChecksumMismatch(SlidewaveError):
    """A download whose SHA-256 does not match the server's."""

    exit_code = 7


_BY_CODE = {
    "INVALID_ARGUMENT": InvalidScenario,
    "RESOURCE_EXHAUSTED": ResourceLimit,
    "UNAUTHENTICATED": AuthenticationError,
    "PERMISSION_DENIED": AuthenticationError,
    "NOT_FOUND": NotFound,
    "ALREADY_EXISTS": Conflict,
    "FAILED_PRECONDITION": Conflict,
    "UNAVAILABLE": ServerUnavailable,
    "DEADLINE_EXCEEDED": ServerUnavailable,
}


_FIELD = re.compile(r"(?:^|;\s+|:\s+)(scenario\.[^\s:;]+): ")


def parse_violations(details: str) -> list[tuple[str, str]]:
    """The server reports scenario errors as "invalid scenario: scenario.FIELD:
    message; scenario.FIELD: message"."""
    marks = list(_FIELD.finditer(details or ""))
    out = []
    for k, m in enumerate(marks):
        end = marks[k + 1].start() if k + 1 < len(marks) else len(details)
        out.append((m.group(1), details[m.end():end].strip()))
    return out


def from_rpc(e: grpc.RpcError) -> SlidewaveError:
    code = e.code().name if e.code() else "UNKNOWN"
    details = e.details() or ""
    cls = _BY_CODE.get(code, SlidewaveError)
    return cls(code, details, parse_violations(details) if cls in (InvalidScenario, ResourceLimit) else [])

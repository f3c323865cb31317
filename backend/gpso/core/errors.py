"""The refusals every layer shares, independent of how they are shown: the API maps each to its
HTTP status (gpso.api.errors), the CLI prints the message.

    ServiceError        a request a service refuses (jobs, comparisons, uploads)
    ├── NotFound        no such object
    ├── Conflict        the request does not fit the object's state
    └── QueueFull       the job queue is at its limit
    Refused             input a stored resource (a DEM, a basemap) cannot take (a ValueError)
"""

from __future__ import annotations

__all__ = ["Conflict", "NotFound", "QueueFull", "Refused", "ServiceError"]


class ServiceError(Exception):
    """A request the service refuses; ``message`` says why, for the operator."""

    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.message = message


class NotFound(ServiceError):
    """No such job, comparison, scenario or upload."""

    def __init__(self, what: str, key: str) -> None:
        super().__init__(f"no {what} {key!r}")


class Conflict(ServiceError):
    """The request does not fit the object's state (e.g. the plan of a job still running)."""


class QueueFull(ServiceError):
    """The queue is at its limit; ``retry_after_s`` is a fair wait before trying again."""

    def __init__(self, message: str, retry_after_s: int) -> None:
        super().__init__(message)
        self.retry_after_s = retry_after_s


class Refused(ValueError):
    """Input a stored resource (a DEM, a basemap) cannot take, or a request it cannot answer:
    ``str(self)`` says why, ``loc`` names the request's field (``file`` by default). The API
    answers it with a 422 naming that field (``gpso.api.errors.refused``) without touching
    what is already stored."""

    def __init__(self, message: str, loc: str = "file") -> None:
        super().__init__(message)
        self.loc = loc

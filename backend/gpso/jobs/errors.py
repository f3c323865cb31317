"""What the job and upload services refuse, independent of how it is shown (the API maps each to
its HTTP status in gpso.api.errors; the CLI prints the message)."""

from __future__ import annotations

__all__ = ["Conflict", "NotFound", "QueueFull", "ServiceError"]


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

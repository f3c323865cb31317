"""The database: every table (``gpso.store.tables``) and the engine, sessions and queue lock
(``gpso.store.database``)."""

from gpso.store.database import Store
from gpso.store.tables import (
    BasemapRow,
    DemRow,
    EventRow,
    FinishRow,
    FlightRow,
    JobRow,
    QueueRow,
    ScenarioRow,
    UploadRow,
    VerdictRow,
    new_id,
    now,
)

__all__ = [
    "BasemapRow",
    "DemRow",
    "EventRow",
    "FinishRow",
    "FlightRow",
    "JobRow",
    "QueueRow",
    "ScenarioRow",
    "Store",
    "UploadRow",
    "VerdictRow",
    "new_id",
    "now",
]

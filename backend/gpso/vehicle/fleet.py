"""Fleet uploads: one tracker of every drone's progress, shared by ``gpso upload`` and the API,
and the API's stored lifecycle of uploads.

- ``FleetUpload`` runs ``mission_protocol.upload_all`` and keeps each drone's state (items
  sent, status, message), calling back after every change: the CLI redraws its table, the
  service stores it.
- ``Uploads`` keeps fleet uploads in the job store (table ``uploads``): the state survives a
  restart, and an upload the server stopped in the middle reads ``interrupted`` for the drones
  that had not finished (what such a vehicle holds is unknown); uploads beyond the newest
  ``KEEP`` are pruned.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from datetime import timedelta

from pydantic import BaseModel, Field
from sqlalchemy import select

from gpso.core.errors import NotFound
from gpso.core.types import DroneStatus
from gpso.store import Store, UploadRow, new_id, now
from gpso.vehicle.layout import Mission
from gpso.vehicle.link import TerrainServer, Vehicle
from gpso.vehicle.mission_protocol import Timeouts, upload_all

__all__ = ["KEEP", "DroneProgress", "FleetUpload", "UploadState", "Uploads"]

#: Uploads kept in the store (the newest; older ones are pruned when a new one starts).
KEEP = 200
#: What an interrupted drone's message says.
INTERRUPTED = "the server stopped during the upload: what the vehicle holds is unknown"


class DroneProgress(BaseModel):
    uav_id: str
    sent: int = 0
    total: int = 0
    status: DroneStatus = "pending"
    message: str = ""
    warnings: list[str] = Field(default_factory=list)


class UploadState(BaseModel):
    id: str
    job_id: str
    done: bool
    drones: list[DroneProgress]
    warnings: list[str] = Field(
        default_factory=list, description="What the operator accepted with accept_risk."
    )


class FleetUpload:
    """Every drone's mission sent at once, with the state of each drone as it goes."""

    def __init__(
        self,
        job_id: str,
        vehicles: list[Vehicle],
        missions: list[Mission],
        warnings: list[str],
        on_change: Callable[[UploadState], None] = lambda _state: None,
        *,
        allow_armed: bool = False,
        terrain: TerrainServer | None = None,
    ) -> None:
        by_id = {m.uav_id: m for m in missions}
        self.vehicles, self.missions, self.on_change = vehicles, missions, on_change
        self.allow_armed, self.terrain = allow_armed, terrain
        self.state = UploadState(
            id=new_id(),
            job_id=job_id,
            done=False,
            warnings=warnings,
            drones=[
                DroneProgress(uav_id=v.uav_id, total=len(by_id[v.uav_id].items)) for v in vehicles
            ],
        )
        self._drones = {d.uav_id: d for d in self.state.drones}
        self._lock = threading.Lock()

    def _sent(self, uav: str, sent: int, total: int) -> None:
        with self._lock:
            d = self._drones[uav]
            d.sent, d.total, d.status = sent, total, "uploading"
            self.on_change(self.state)

    def run(self, timeouts: Timeouts) -> UploadState:
        """Upload and verify every mission (never raises); the final state."""
        results = upload_all(
            self.vehicles,
            self.missions,
            allow_armed=self.allow_armed,
            timeouts=timeouts,
            progress=self._sent,
            terrain=self.terrain,
        )
        with self._lock:
            for r in results:
                d = self._drones[r.uav_id]
                d.status, d.message, d.warnings, d.sent = r.status, r.message, r.warnings, r.sent
            self.state.done = True
            self.on_change(self.state)
        return self.state


class Uploads:
    """Fleet uploads stored beside the jobs."""

    def __init__(self, store: Store) -> None:
        self.store = store

    def _save(self, state: UploadState) -> None:
        with self.store.session() as s:
            row = s.get(UploadRow, state.id)
            if row is None or row.done:  # pruned, or already ended (interrupted by a restart)
                return
            row.done = state.done
            row.drones = [d.model_dump() for d in state.drones]

    def start(self, upload: FleetUpload, timeouts: Timeouts) -> UploadState:
        """Store the upload and run it in a thread; its state as stored now."""
        state = upload.state
        with self.store.session() as s:
            s.add(
                UploadRow(
                    id=state.id,
                    job_id=state.job_id,
                    done=False,
                    warnings=state.warnings,
                    drones=[d.model_dump() for d in state.drones],
                )
            )
        self.prune()
        snapshot = state.model_copy(deep=True)
        upload.on_change = self._save
        threading.Thread(
            target=upload.run, args=(timeouts,), name=f"upload-{state.id}", daemon=True
        ).start()
        return snapshot

    def get(self, upload_id: str) -> UploadState:
        with self.store.session() as s:
            row = s.get(UploadRow, upload_id)
            if row is None:
                raise NotFound("upload", upload_id)
            return UploadState(
                id=row.id,
                job_id=row.job_id,
                done=row.done,
                drones=[DroneProgress.model_validate(d) for d in row.drones],
                warnings=list(row.warnings),
            )

    def recover(self) -> None:
        """Uploads a stopped server left unfinished: each drone not finished is
        ``interrupted``, and the upload is done."""
        with self.store.session() as s:
            for row in s.scalars(select(UploadRow).where(UploadRow.done.is_(False))):
                drones = [DroneProgress.model_validate(d) for d in row.drones]
                for d in drones:
                    if d.status in ("pending", "uploading"):
                        d.status, d.message = "interrupted", INTERRUPTED
                row.drones, row.done = [d.model_dump() for d in drones], True

    def prune(self, keep: int = KEEP, max_age: timedelta = timedelta(days=30)) -> None:
        """Finished uploads beyond the newest ``keep``, or older than ``max_age``, deleted."""
        with self.store.session() as s:
            finished = s.scalars(
                select(UploadRow)
                .where(UploadRow.done.is_(True))
                .order_by(UploadRow.created_at.desc())
            ).all()
            cutoff = now() - max_age
            for i, row in enumerate(finished):
                if i >= keep or row.created_at < cutoff:
                    s.delete(row)
